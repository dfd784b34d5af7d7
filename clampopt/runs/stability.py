"""``stability``: lift-off, slip and restraint at every contact and instant of a pass
(docs/model.md Section 7, paper eqs. (23)-(25)), with the chatter verdict at the operating point."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clampopt.checks.stability import Margins, PassEvaluator
from clampopt.io import chatter_results, plots, results
from clampopt.model.case import Case
from clampopt.model.response import PassSetup
from clampopt.registry import CRITERIA
from clampopt.runs._common import (CHECK_WORDS, OptionError, choice, clamp_forces, headline, plot_base, plot_path,
                                   limiting_text, resolve_pass, verdict_text)



def criterion_name(case: Case, criterion: str | None) -> str:
    """The criterion to use (``None``: the configuration's), checked against the registry
    (:class:`~clampopt.runs._common.OptionChoiceError` for ``--criterion``)."""
    return choice(CRITERIA, criterion or case.analysis.criterion, "--criterion")


def deciding_checks_text(criterion: str) -> str:
    """'lift-off and restraint', 'lift-off and local slip': the checks that decide."""
    checks = CRITERIA.get(criterion).deciding_checks
    return " and ".join(CHECK_WORDS.get(c, c) for c in checks)


@dataclass(frozen=True)
class StabilityRun:
    """Every check of one pass for one set of clamp forces."""

    case: Case
    pass_index: int
    clamp_forces_n: np.ndarray
    criterion: str
    quasi_static: bool
    setup: PassSetup
    margins: Margins
    check: object | None = None  # NonlinearPassResult at every sampled position (certified criterion)
    chatter_limit: object | None = None  # ChatterAdvice at the forces (clampopt.checks.chatter.advice)
    #: HarmonicsCoverage at the forces under a fast criterion (clampopt.checks.harmonics)
    harmonics: object | None = None

    @property
    def stable(self) -> bool:
        return bool(self.margins.stable)

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.default_path(self.case, self.pass_index, "stability", results_dir)

    def write(self, path: str | Path) -> Path:
        """``/stability`` (attribute ``quasi_static``)."""
        with results.result_file(path, self.case, "stability", self.pass_index) as f:
            results.write_workpiece(f, self.setup.masses[0], self.setup.workpiece)
            g = results.write_stability(f, self.margins, self.setup)
            g.attrs["quasi_static"] = self.quasi_static
            chatter_results.write_chatter_check(g, self.margins, self.setup)
            if self.chatter_limit is not None:
                chatter_results.write_chatter_limit(g, self.chatter_limit)
            if self.harmonics is not None:
                results.write_harmonics_coverage(g, self.harmonics)
            if self.check is not None:
                nl = results.write_nonlinear(g, self.check, self.setup, "nonlinear")
                chatter_results.write_regeneration(nl, self.check)
        return Path(path)

    def plot(self, path: str | Path) -> list[Path]:
        """``stability.png`` (the checks per contact, restraint factor along the pass) and
        ``checks_along_pass.png`` (every check against the tool position) next to ``path``."""
        base = plot_base(path, "stability.h5")
        return plot_checks(self.case, self.pass_index, self.margins, self.setup.fronts_m, self.check, self.setup,
                           plot_path(base, "stability", "stability.png"), plot_path(base, "stability", "checks_along_pass.png"),
                           f"stability{' (quasi-static)' if self.quasi_static else ''}")


def nonlinear_along_pass(check, setup) -> "plots.NonlinearAlongPass | None":
    """The nonlinear check of a run for :func:`clampopt.io.plots.checks_along_pass`."""
    if check is None:
        return None
    return plots.NonlinearAlongPass(setup.fronts_m[check.positions] * 1e3, check.min_normal_force_n, check.stable_at)


def plot_checks(case: Case, pass_index: int, margins, fronts_m, check, setup, stems_path: Path, along_path: Path,
                what: str) -> list[Path]:
    """The two stability figures of a set of margins (``stability`` and ``optimize``)."""
    deciding = CRITERIA.get(margins.criterion).deciding_checks
    title = headline(case, pass_index, what, margins.clamp_forces_n, margins.criterion)
    verdict = verdict_text(margins)
    return [plots.stability_stems(stems_path, case.fixture.names, margins, np.asarray(fronts_m) * 1e3, deciding,
                                  title, verdict, margins.stable),
            plots.checks_along_pass(along_path, case.fixture.names, np.asarray(fronts_m) * 1e3,
                                    margins.liftoff_ratio_along_pass, margins.restraint_along_pass, deciding,
                                    nonlinear_along_pass(check, setup), title, verdict, margins.stable)]


def run_stability(case: Case, pass_index: int | str = 1, clamp_forces_n=None, criterion: str | None = None,
                  quasi_static: bool = False) -> StabilityRun:
    """Evaluate every check of ``pass_index`` at ``clamp_forces_n`` (N; default: the
    configuration's) under ``criterion`` (a :data:`clampopt.registry.CRITERIA` name or alias;
    default: the configuration's). ``quasi_static``: the static response to the instantaneous
    force (no inertia). Raises ``StaticInfeasibleError`` when the clamps cannot hold."""
    k = resolve_pass(case, pass_index)
    forces = clamp_forces(case, clamp_forces_n)
    crit = criterion_name(case, criterion)
    obj = CRITERIA.get(crit)
    if not getattr(obj, "certified", False):
        from clampopt.checks.harmonics import harmonics_coverage

        ev = PassEvaluator(case, k, crit, quasi_static=quasi_static)
        cover = None if quasi_static else harmonics_coverage(case, ev.setup, forces)
        return _over_set(_with_chatter_limit(StabilityRun(case, k, forces, crit, quasi_static, ev.setup,
                                                          ev(forces), harmonics=cover)))
    if quasi_static:
        raise OptionError("--quasi-static: the nonlinear criterion is decided by the dynamic simulation; "
                          "use --criterion liftoff-restraint or paper")
    from clampopt.checks.criteria import with_yield
    from clampopt.checks.nonlinear import simulate_pass_nonlinear

    ev = PassEvaluator(case, k, obj.screen)
    check = simulate_pass_nonlinear(case, ev.setup, forces)
    return _over_set(_with_chatter_limit(StabilityRun(case, k, forces, crit, False, ev.setup,
                                                      with_yield(obj.verdict(ev(forces), check)), check)))


def _over_set(run: StabilityRun) -> StabilityRun:
    """With an uncertainty set, the verdict is over the set: the nominal checks above, and
    :func:`clampopt.runs.robust.holds_over_set` (limiting check 'uncertainty set' when the
    nominal inputs hold but a scenario of the set fails)."""
    from dataclasses import replace

    if run.case.uncertainty is None or run.quasi_static or not run.margins.stable:
        return run
    from clampopt.runs.robust import failing_scenario

    certified = bool(getattr(CRITERIA.get(run.criterion), "certified", False))
    sc = failing_scenario(run.case, run.pass_index, run.clamp_forces_n, run.criterion, certified)
    if sc is None:
        return run
    there, utilisation = _in_scenario(run, sc, certified)
    return replace(run, margins=replace(run.margins, stable=False, limiting_check="uncertainty set",
                                        limiting_contact=f"the scenario {sc.describe()}: {there}",
                                        utilization=utilisation))


def _in_scenario(run: StabilityRun, sc, certified: bool) -> tuple[str, float]:
    """What fails in the scenario ``sc`` at the forces the actuators apply there, ``F (1 -
    accuracy)``, and its utilisation: the deciding checks once more on the scenario's case (the
    verdict's utilisation is the set's, not the nominal inputs')."""
    from clampopt.checks.criteria import with_yield
    from clampopt.checks.nonlinear import simulate_pass_nonlinear
    from clampopt.model.statics import StaticInfeasibleError
    from clampopt.study.robust import scenario_case

    case = scenario_case(run.case, sc)
    applied = run.case.uncertainty.applied_forces_n(np.asarray(run.clamp_forces_n, float))
    obj = CRITERIA.get(run.criterion)
    try:
        if certified:
            ev = PassEvaluator(case, run.pass_index, obj.screen)
            m = with_yield(obj.verdict(ev(applied), simulate_pass_nonlinear(case, ev.setup, applied)))
        else:
            m = PassEvaluator(case, run.pass_index, run.criterion)(applied, all_checks=True)
    except StaticInfeasibleError:
        return "no static equilibrium there", float("inf")
    if m.stable:  # the set's deciding check failed there, this re-check of every check holds: say so
        return "its deciding check fails there", max(float(m.utilization), 1.0)
    return f"{limiting_text(m.limiting_check, m.limiting_contact)} there", float(m.utilization)


def _with_chatter_limit(run: StabilityRun) -> StabilityRun:
    """The chatter figures at the forces checked (the advice when they chatter)."""
    from dataclasses import replace

    from clampopt.checks.chatter.advice import chatter_limit

    return replace(run, chatter_limit=chatter_limit(run.case, run.setup, run.margins, run.clamp_forces_n))


def holds(case: Case, pass_index: int | str, clamp_forces_n, criterion: str | None = None) -> bool:
    """Whether ``criterion`` holds at ``pass_index`` for ``clamp_forces_n``: the verdict of
    :func:`run_stability`, computed for a yes/no answer. A fast criterion: every check (chatter
    included, as ``stability``). A certified one: the nonlinear check at every sampled position,
    stopping at the first that fails, with the yield constraint under ``contact_yield:
    enforce`` (:class:`clampopt.study.certify.NonlinearOracle`); the fast checks, which do not
    decide there, are left out. Unstable when the clamps cannot hold the workpiece statically.
    With an uncertainty set: over the set (:func:`clampopt.runs.robust.holds_over_set`)."""
    from clampopt.model.statics import StaticInfeasibleError

    k = resolve_pass(case, pass_index)
    forces = clamp_forces(case, clamp_forces_n)
    crit = criterion_name(case, criterion)
    obj = CRITERIA.get(crit)
    if case.uncertainty is not None:  # over the set (docs/robustness.md)
        from clampopt.runs.robust import holds_over_set

        try:
            return holds_over_set(case, k, forces, crit, bool(getattr(obj, "certified", False)))
        except StaticInfeasibleError:
            return False
    try:
        if not getattr(obj, "certified", False):
            return bool(PassEvaluator(case, k, crit)(forces).stable)
        from clampopt.study.certify import NonlinearOracle

        # a verification, not a search: every revolution (no steady-state exit)
        return NonlinearOracle(case, PassEvaluator(case, k, obj.screen).setup, steady_exit=False).check(
            forces, full=True)[0]
    except StaticInfeasibleError:
        return False
