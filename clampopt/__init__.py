"""clampopt: minimum clamping forces for a fixtured workpiece under milling vibration."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("clampopt")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.1.0+source"
