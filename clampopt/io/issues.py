"""The lines of a configuration error: :class:`ConfigIssue` (field path, value given, what is
allowed) and :class:`ConfigError`, shared by the schema translation and the physical checks
(:mod:`clampopt.io.validate`, :mod:`clampopt.io.consistency`, :mod:`clampopt.io.plausible`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_SHOWN_CHARS = 120  # of a value in a message


@dataclass(frozen=True)
class ConfigIssue:
    path: str  # field path, e.g. fixture.contacts[0].position_mm
    value: object
    allowed: str

    def __str__(self) -> str:
        shown = repr(_plain(self.value))
        if len(shown) > MAX_SHOWN_CHARS:  # a huge value (e.g. an expanded alias tree) is shown cut
            shown = f"{shown[:MAX_SHOWN_CHARS]}... ({len(shown)} characters)"
        return f"{self.path} = {shown}: {self.allowed}"


class ConfigError(ValueError):
    """A configuration that cannot be used; ``issues`` lists every problem found."""

    def __init__(self, source: str, issues: list[ConfigIssue]):
        self.source = source
        self.issues = issues
        lines = [f"invalid configuration {source}:"] + [f"  - {i}" for i in issues]
        super().__init__("\n".join(lines))


def _plain(value):
    """``value`` with numpy scalars and arrays as Python numbers and lists, so that a message
    shows ``-60.0``, not ``np.float64(-60.0)`` (numpy 2's repr)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value
