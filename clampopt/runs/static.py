"""``static``: the contact state the clamps produce before a pass starts (docs/model.md Section 3).

The minimum-complementary-energy problem of the fixture at the pass's mass properties
(paper eqs. (12)-(20)), solved for given clamp forces.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clampopt.io import plots, results
from clampopt.model.case import Case
from clampopt.model.geometry import MassProperties
from clampopt.model.statics import StaticSolution, solve_static, static_problem, zero_preload
from clampopt.runs._common import clamp_forces, headline, plot_base, resolve_pass


@dataclass(frozen=True)
class StaticRun:
    """Static contact forces and deformations at the start of one pass."""

    case: Case
    pass_index: int
    clamp_forces_n: np.ndarray
    mass: MassProperties
    solution: StaticSolution

    @property
    def level_and_stripe(self) -> tuple[int, int]:
        return self.case.workpiece.tool_path.level_and_stripe(self.pass_index)

    @property
    def over_yield(self) -> list[str]:
        """Contacts whose normal force exceeds the yield force ``P_y`` of eq. (21)."""
        return [n for n, u in zip(self.case.fixture.names, self.solution.yield_utilization) if u > 1]

    @property
    def zero_preload(self) -> np.ndarray:
        """(n_c,) bool: locators without preload under clamping alone."""
        return zero_preload(self.solution, self.case.fixture.n_locators)

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.default_path(self.case, self.pass_index, "static", results_dir)

    def write(self, path: str | Path) -> Path:
        """``static.h5``: ``/contacts``, ``/workpiece``, ``/static``."""
        with results.result_file(path, self.case, "static", self.pass_index) as f:
            results.write_workpiece(f, self.mass)
            results.write_static(f, self.solution, zero_preload=self.zero_preload)
        return Path(path)

    def plot(self, path: str | Path) -> list[Path]:
        """``static.png`` (forces against their friction and yield limits) next to ``path``."""
        fx = self.case.fixture
        out = plot_base(path, "static.h5").with_suffix(".png")
        sol = self.solution
        return [plots.static_forces(out, fx.names, sol.normal_force_n, sol.tangential_force_n,
                                    fx.laws.friction_coefficient, fx.laws.yield_force_n,
                                    headline(self.case, self.pass_index, "static contact forces before the pass",
                                             self.clamp_forces_n), self.zero_preload)]


def run_static(case: Case, pass_index: int | str = 1, clamp_forces_n=None) -> StaticRun:
    """Solve the static contact problem at the start of ``pass_index`` (1-based, or
    ``'first'``/``'last'``) for ``clamp_forces_n`` (N; default: the configuration's).
    Raises :class:`~clampopt.model.statics.StaticInfeasibleError` when the clamps cannot hold
    the workpiece."""
    k = resolve_pass(case, pass_index)
    forces = clamp_forces(case, clamp_forces_n)
    mass = case.workpiece.at_pass(k)
    problem = static_problem(case.fixture, mass, case.gravity_m_per_s2)
    return StaticRun(case, k, forces, mass, solve_static(problem, forces))
