"""Plots written next to the result files (matplotlib, no screen needed), one module per
command family (:mod:`.static`, :mod:`.modal`, :mod:`.response` for simulate, :mod:`.stability`,
:mod:`.optimize` for optimize and schedule, :mod:`.toolpath`) in the one style of :mod:`.style` (issue 18).

The names are loaded on first use (PEP 562 ``__getattr__``): importing the package costs
nothing, so a command that writes no plot (``--no-plots``, ``info``, every chunk of
``make all-passes``) never imports matplotlib (0.9 s of each process's start-up)."""

from __future__ import annotations

import importlib

#: public name -> the module of the package that defines it
_WHERE = {
    "modal_sweep": "modal", "participation": "modal",
    "DirectionSearch": "optimize", "Series": "optimize", "convergence": "optimize", "nonlinear": "optimize",
    "schedule": "optimize",
    "MotionRun": "response", "contact_motion": "response", "cutting_force": "response", "lobes": "response",
    "time_domain": "response",
    "NonlinearAlongPass": "stability", "checks_along_pass": "stability", "stability_stems": "stability",
    "static_forces": "static",
    "toolpath_figure": "toolpath",
    "FAILS": "style", "HOLDS": "style", "LINESTYLES": "style", "MARKERS": "style", "SCREEN": "style", "UM": "style",
    "_save": "style", "plt": "style", "verdict_word": "style",
}
_MODULES = ("modal", "optimize", "response", "stability", "static", "style", "toolpath")

__all__ = ["DirectionSearch", "MotionRun", "NonlinearAlongPass", "Series", "checks_along_pass", "contact_motion",
           "convergence", "cutting_force", "lobes", "modal_sweep", "nonlinear", "participation", "schedule",
           "stability_stems", "static_forces", "time_domain", "toolpath_figure", "verdict_word"]


def __getattr__(name: str):
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE) | set(_MODULES))
