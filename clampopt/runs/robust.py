"""A pass's answer over the configuration's uncertainty set (:mod:`clampopt.study.robust`,
docs/robustness.md): the scenario-set rounds around the ordinary searches, the worst case
at each answer, and the answer reported on the nominal case with the set's record."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from clampopt.checks.stability import uncapped
from clampopt.model.workpiece_models import decision_setup
from clampopt.model.uncertainty import SEARCHED, Scenario
from clampopt.registry import CRITERIA
from clampopt.study.robust import (MAX_ROUNDS, DecidingCheck, RobustRecord, ScenarioEvaluator, evaluator_member,
                                   input_names, worst_scenarios)


def deciding_check(case, k: int, criterion: str, certified: bool):
    """``(scenario, applied forces) -> holds?`` under the deciding criterion: the full
    nonlinear check at every position (certified) or the fast criterion with every check
    (:class:`clampopt.study.robust.DecidingCheck`, one check kept a scenario)."""
    check = DecidingCheck(case, k, criterion, certified)
    return lambda sc, f: check(sc, f, full=True)


def holds_over_set(case, k: int, clamp_forces_n, criterion: str, certified: bool) -> bool:
    """Whether the setting ``clamp_forces_n`` holds over the case's uncertainty set at pass
    ``k`` (a step of a schedule, the constant forces): :func:`failing_scenario` finds none."""
    return failing_scenario(case, k, clamp_forces_n, criterion, certified) is None


def failing_scenario(case, k: int, clamp_forces_n, criterion: str, certified: bool):
    """A scenario of the uncertainty set where the setting ``clamp_forces_n`` fails at pass
    ``k`` (None: none found): the deciding check at ``F (1 - accuracy)`` in the monotone worst
    corner, then in the worst scenarios the worst-case search finds at that setting
    (:func:`clampopt.study.robust.worst_scenarios`)."""
    uset = case.uncertainty
    screen = CRITERIA.get(criterion).screen if certified else criterion
    check = deciding_check(case, k, criterion, certified)
    f = np.asarray(clamp_forces_n, float)
    corner = uset.worst_corner()
    if not check(corner, uset.applied_forces_n(f)):
        return corner
    return worst_scenarios(case, k, f, check, screen, known=[corner], certified=certified, first_only=True).failing


def infeasible_inputs(case, k: int, criterion: str, certified: bool, upper_n) -> list[str]:
    """The inputs that alone make the upper bounds fail (each at its worst, the others
    nominal; a searched input at both ends of its range)."""
    uset, holds = case.uncertainty, deciding_check(case, k, criterion, certified)
    out = []
    if uset.friction_range is not None and not holds(Scenario(friction_coefficient=uset.friction_range[0]), upper_n):
        out.append(f"friction_coefficient (at {uset.friction_range[0]:g})")
    if uset.cutting_scatter and not holds(Scenario(cutting_factor=1 + uset.cutting_scatter), upper_n):
        out.append(f"cutting_coefficients (x{1 + uset.cutting_scatter:g})")
    for i in uset.searched:
        for sign in (-1.0, 1.0):
            f = np.ones(len(SEARCHED))
            f[i] = 1 + sign * uset.scatter[i]
            if not holds(Scenario(factors=tuple(f)), upper_n):
                out.append(f"{SEARCHED[i]} (x{f[i]:g})")
                break
    if np.any(uset.clamp_accuracy) and not holds(Scenario(), uset.applied_forces_n(upper_n)):
        out.append("clamp_force_accuracy")
    return out


def run_robust(case, k: int, o, crit, progress, start, solve):
    """``solve(case, k, o, crit, progress, start, scenarios=...)`` (the ordinary search over a
    scenario set) in rounds until the worst-case search at the answer finds no failing
    scenario (at most :data:`MAX_ROUNDS`)."""
    uset = case.uncertainty
    certified = bool(getattr(crit, "certified", False))
    screen = crit.screen if certified else o.criterion
    holds = deciding_check(case, k, o.criterion, certified)
    scenarios = [uset.worst_corner()]  # a continued pass starts with its predecessor's set
    scenarios += [sc for sc in getattr(start, "scenarios", ()) if sc not in scenarios]
    tried = checked = 0
    verified, wc, message = False, None, ""
    first = None
    for rnd in range(1, MAX_ROUNDS + 1):
        # every round searches as the pass would: a later round started locally from the previous
        # round's answer found a worse branch and needed a round more (pocket-pads pass 1, measured
        # with the first, fast-check screen: 6613 N in 3 rounds against 6409 N in 2)
        run = solve(case, k, o, crit, progress, start, scenarios=scenarios)
        first = first or run
        if not run.result.stable:
            upper = case.fixture.clamp_bounds(o.settings.lower_bound_n, o.settings.upper_bound_ceiling_n)[1]
            names = infeasible_inputs(case, k, o.criterion, certified, upper)
            message = ("no clamp forces within the bounds hold over the uncertainty set"
                       + (f": infeasible because of {', '.join(names)}" if names else
                          ": no single input alone; their combination"))
            break
        wc = worst_scenarios(case, k, run.result.clamp_forces_n, holds, screen, known=scenarios, certified=certified)
        tried, checked = tried + len(wc.tried), checked + len(wc.checked)
        if progress:
            progress(f"robust round {rnd}: {len(scenarios)} scenarios, worst case tried {len(wc.tried)}, "
                     + ("none fails" if wc.failing is None else f"fails at {wc.failing.describe()}"))
        if wc.failing is None:
            verified = True
            break
        scenarios.extend(wc.failures)
    else:
        message = (f"the worst-case search still found a failing scenario after {MAX_ROUNDS} rounds: "
                   "not certified over the uncertainty set")
    worst = wc.worst if wc is not None else scenarios[0]
    score = float(wc.scores.max()) if wc is not None and len(wc.scores) else float("nan")
    record = RobustRecord(list(scenarios), rnd, worst, score, tried, checked, verified, uset.clamp_accuracy.copy(),
                          message, infeasible=not run.result.stable)
    return replace(_on_nominal(case, k, o, run, record, certified, crit), continuation=first.continuation)


def _on_nominal(case, k, o, run, record, certified, crit):
    """The answer reported with the set's worst margins, on the nominal case (its setup for
    the plots and the chatter figures); unverified over the set: not stable."""
    from clampopt.checks.criteria import with_yield

    margins = run.result.margins  # every check over the set the last round solved on
    if not record.verified:  # the set grew after the last solve: its margins over the larger set
        crit_name = crit.screen if certified else o.criterion
        ev = ScenarioEvaluator(case.uncertainty, [evaluator_member(case, k, crit_name, s) for s in record.scenarios])
        margins = ev(run.result.clamp_forces_n, all_checks=True)
        if certified and run.check is not None:
            margins = with_yield(crit.verdict(margins, run.check))
    stable = bool(run.result.stable and record.verified and margins.stable)
    # the set's words first (which input makes it infeasible), then the search's own
    message = "; ".join(m for m in (record.message, run.result.message) if m)
    result = replace(run.result, margins=margins, stable=stable, message=message)
    return replace(run, case=case, setup=decision_setup(uncapped(case), k), result=result, robust=record)


__all__ = ["run_robust", "input_names"]
