"""Plots written next to the result files (matplotlib, no screen needed), one module per
command family (:mod:`.static`, :mod:`.modal`, :mod:`.response` for simulate, :mod:`.stability`,
:mod:`.optimize` for optimize and schedule, :mod:`.toolpath`) in the one style of :mod:`.style` (issue 18)."""

from __future__ import annotations

from clampopt.io.plots.modal import modal_sweep, participation
from clampopt.io.plots.optimize import DirectionSearch, Series, convergence, nonlinear, schedule
from clampopt.io.plots.response import MotionRun, contact_motion, cutting_force, lobes, time_domain
from clampopt.io.plots.stability import NonlinearAlongPass, checks_along_pass, stability_stems
from clampopt.io.plots.static import static_forces
from clampopt.io.plots.style import (FAILS, HOLDS, LINESTYLES, MARKERS, SCREEN, UM, _save, plt,  # noqa: F401 (re-exported)
                                     verdict_word)

__all__ = ["DirectionSearch", "MotionRun", "NonlinearAlongPass", "Series", "checks_along_pass", "contact_motion",
           "convergence", "cutting_force", "lobes", "modal_sweep", "nonlinear", "participation", "schedule",
           "stability_stems", "static_forces", "time_domain", "verdict_word"]
