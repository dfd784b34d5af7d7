"""The robust certificate (docs/model.md 8.7, docs/robustness.md): the smallest clamp
forces that hold the deciding criterion at every sampled position for every input of the
uncertainty set, set at ``F`` and delivered at ``F (1 - accuracy)``.

A scenario-set (cutting-plane) method:

1. the set starts with the monotone inputs' worst corner at the nominal searched inputs
   (:meth:`~clampopt.model.uncertainty.UncertaintySet.worst_corner`);
2. the pass is solved with a check that holds only when it holds in every scenario of the set
   (:class:`ScenarioOracle` for the certified criterion, :class:`ScenarioEvaluator` for a fast
   one): the ordinary searches, unchanged;
3. the worst case at that answer is searched over the non-monotone inputs
   (:func:`worst_scenarios`: the box's corners up to 6 inputs, else its axis points, plus
   ``samples`` Halton points, ranked by :class:`Screen`: the deciding utilisation, the
   nonlinear check's own under the certified criterion, and the chatter spectral radius);
   the deciding check runs at the worst three (every failing one joins the set) and, when
   they hold, at every scenario the screen puts near or past the limit up to the first that
   fails; the pass is solved again over the larger set (at most :data:`MAX_ROUNDS` rounds).

Each round's set contains the previous one, so the exact minima do not decrease; the search
stops when no checked scenario fails. The out-of-sample validation (tests and
``benchmarks``) draws the whole set at random, monotone inputs included.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace

import numpy as np

from clampopt.checks.stability import PassEvaluator
from clampopt.model.case import Case
from clampopt.model.workpiece_models import decision_setup
from clampopt.model.statics import StaticInfeasibleError
from clampopt.model.uncertainty import SEARCHED, Scenario, UncertaintySet, perturbed
from clampopt.study.certify import halton

#: scenario-set rounds at most (each adds the failing scenarios found at the previous answer)
MAX_ROUNDS = 5
#: scenarios the deciding check is run at, per round (the screen ranks them) ...
CHECKED_PER_ROUND = 3
#: ... and, when those hold, every other one whose score is at least this, to the first that
#: fails: a screen that says "near or past the limit" is never overruled by its own ranking (it
#: looks at 3 positions, the deciding check at every one)
NEAR_LIMIT = 0.98
#: corners of the searched box are tried up to this many searched inputs (2^6 = 64)
MAX_CORNER_INPUTS = 6


@dataclass
class Member:
    """One scenario of the set: its case, pass setup and check (evaluator or oracle)."""

    scenario: Scenario
    case: Case
    check: object


class _Members:
    """The scenarios of a set and the forces their actuators deliver."""

    def __init__(self, uset: UncertaintySet, members: list[Member]):
        self.uset, self.members = uset, members

    def applied(self, clamp_forces_n) -> np.ndarray:
        return self.uset.applied_forces_n(clamp_forces_n)

    def promote(self, i: int) -> None:
        """Member ``i`` failed: try it first next time."""
        if i:
            self.members.insert(0, self.members.pop(i))


class ScenarioOracle(_Members):
    """``F -> holds?`` in every scenario of the set (the certified criterion's
    :class:`~clampopt.study.oracle.NonlinearOracle` of each), at ``F (1 - accuracy)``."""

    @property
    def order(self) -> list[int]:
        return sorted({p for m in self.members for p in m.check.order})

    @property
    def simulations(self) -> int:
        return sum(m.check.simulations for m in self.members)

    def seed_active(self, positions) -> None:
        """Every scenario's search starts with ``positions`` active (continuation)."""
        for m in self.members:
            m.check.seed_active(positions)

    def check(self, clamp_forces_n, full: bool = False):
        f = self.applied(clamp_forces_n)
        for i, m in enumerate(self.members):
            ok, at = m.check.check(f, full)
            if not ok:
                self.promote(i)
                return False, at
        return True, None

    def confirm(self, clamp_forces_n):
        """The certificate in every scenario; the first failing one's record, else the
        worst-corner scenario's (the set's first)."""
        f = self.applied(clamp_forces_n)
        first = None
        for i, m in enumerate(list(self.members)):
            cert = m.check.confirm(f)
            if not cert.stable:
                self.promote(i)
                return cert
            first = first or cert
        return first


class ScenarioEvaluator(_Members):
    """A fast criterion's evaluator over the set: the margins of the scenario that ranks worst
    at ``F (1 - accuracy)``, reported at the forces set (``F``). Anything else is the nominal
    member's (the first): setup, criterion, ranking."""

    def __getattr__(self, name):
        if name in ("members", "uset"):
            raise AttributeError(name)
        return getattr(self.members[0].check, name)

    @property
    def chatter_in_search(self) -> bool:
        return self.members[0].check.chatter_in_search

    @chatter_in_search.setter
    def chatter_in_search(self, value: bool) -> None:
        for m in self.members:
            m.check.chatter_in_search = value

    @property
    def evaluations(self) -> int:
        return sum(m.check.evaluations for m in self.members)

    def _worst(self, f, ms):
        """The failing scenario that ranks worst, else the one closest to failing (largest
        deciding utilisation, then chatter spectral radius)."""
        failing = [m for m in ms if not m.stable]
        if failing:
            worst = max(failing, key=self.members[0].check.rank_key)
        else:
            worst = max(ms, key=lambda m: (m.utilization, np.nan_to_num(m.chatter_spectral_radius, nan=0.0)))
        return replace(worst, clamp_forces_n=np.asarray(f, float))

    def __call__(self, clamp_forces_n, all_checks: bool = True):
        a = self.applied(clamp_forces_n)
        return self._worst(clamp_forces_n, [m.check(a, all_checks=all_checks) for m in self.members])

    def batch(self, clamp_forces_n, all_checks: bool = False):
        f = np.asarray(clamp_forces_n, float)
        a = f * (1.0 - self.uset.clamp_accuracy)[None, :]
        per = [m.check.batch(a, all_checks=all_checks) for m in self.members]
        return [self._worst(f[i], [p[i] for p in per]) for i in range(len(f))]


def scenario_case(case: Case, scenario: Scenario) -> Case:
    """The scenario's case, with no uncertainty left in it."""
    return replace(perturbed(case, scenario), uncertainty=None)


def evaluator_member(case: Case, k: int, criterion: str, scenario: Scenario, screen: bool = False) -> Member:
    c = scenario_case(case, scenario)
    return Member(scenario, c, PassEvaluator(c, k, criterion, screen=screen))


def oracle_member(case: Case, k: int, scenario: Scenario) -> Member:
    from clampopt.study.oracle import NonlinearOracle

    c = scenario_case(case, scenario)
    return Member(scenario, c, NonlinearOracle(c, decision_setup(c, k)))


class DecidingCheck:
    """``(scenario, F) -> holds?`` under the deciding criterion, one setup and check a scenario
    (kept: a scenario checked again reuses its setup, active positions and cache). ``full``:
    the certificate's check (every position, chatter included); else, under the certified
    criterion, on ``active`` positions, and under a fast one with chatter at the positions
    that have failed it so far. The nonlinear check runs every revolution unless
    ``steady_exit`` (the margins' brackets: :mod:`clampopt.study.margins`)."""

    def __init__(self, case: Case, k: int, criterion: str, certified: bool, active=None, steady_exit: bool = False):
        self.case, self.k, self.criterion, self.certified = case, k, criterion, certified
        self.steady_exit = steady_exit
        self.active = None if active is None or len(active) == 0 else [int(p) for p in active]
        self._checks: dict[Scenario, object] = {}
        self._known: set[tuple] = set()  # (scenario, forces) whose full check is known to hold
        self.calls = 0

    @staticmethod
    def _key(sc: Scenario, clamp_forces_n) -> tuple:
        return sc, tuple(np.round(np.asarray(clamp_forces_n, float), 6))

    def known_to_hold(self, sc: Scenario, clamp_forces_n) -> None:
        """Record that the full check holds at ``(sc, F)`` (the answer's own certificate): a
        check there, full or not, is answered without integrating (the certificate runs every
        revolution; a check that stops at the steady state holds wherever it does)."""
        self._known.add(self._key(sc, clamp_forces_n))

    def _check(self, sc: Scenario):
        if sc not in self._checks:
            c = scenario_case(self.case, sc)
            if self.certified:
                from clampopt.study.oracle import NonlinearOracle

                oracle = NonlinearOracle(c, decision_setup(c, self.k), steady_exit=self.steady_exit)
                if self.active is not None:
                    oracle.seed_active(self.active)
                self._checks[sc] = oracle
            else:
                ev = PassEvaluator(c, self.k, self.criterion)
                ev.chatter_in_search = True  # chatter at its active positions; ``full``: everywhere
                self._checks[sc] = ev
        return self._checks[sc]

    def __call__(self, sc: Scenario, clamp_forces_n, full: bool = False) -> bool:
        """The check (a fast criterion: chatter at the positions that have failed it so far;
        ``full``: at every position that cuts, as the answer's own evaluation)."""
        if self._key(sc, clamp_forces_n) in self._known:
            return True
        self.calls += 1
        chk = self._check(sc)
        f = np.asarray(clamp_forces_n, float)
        if self.certified:  # full: every position; else the positions that decided the search
            return bool(chk.check(f, full=full or self.active is None)[0])
        try:
            return bool(chk(f, all_checks=full).stable)
        except StaticInfeasibleError:
            return False

    def confirmed(self, compute, at) -> float:
        """``compute()`` again until the full check holds at ``at(value)`` (a failing position
        joins the active set, so the next bracket sees it); nan after three tries."""
        for _ in range(3):
            v = compute()
            if not np.isfinite(v) or (self.certified and self.active is None):
                return v
            sc, f = at(v)
            if self(sc, f, full=True):
                return v
        return float("nan")


def candidate_scenarios(uset: UncertaintySet) -> list[Scenario]:
    """The scenarios the worst-case search tries: the searched box's corners (up to
    :data:`MAX_CORNER_INPUTS` inputs; more: its 2k axis points), ``samples`` Halton points
    in the box and its centre, each with the monotone inputs at their worst corner."""
    k = len(uset.searched)
    units: list[np.ndarray] = [np.zeros(k)]
    if k:
        if k <= MAX_CORNER_INPUTS:
            units += [np.array(c, float) for c in itertools.product((-1.0, 1.0), repeat=k)]
        else:
            units += [s * np.eye(k)[i] for i in range(k) for s in (-1.0, 1.0)]
        units += list(2.0 * halton(uset.samples, k) - 1.0)
    return [uset.worst_corner(uset.factors_at(u)) for u in units]


#: positions the screen looks at a scenario (those of largest radius, and under the certified
#: criterion of smallest nonlinear separation margin, at the first scenario screened)
SCREEN_POSITIONS = 3


class Screen:
    """The score of scenarios at one answer: how close each is to failing (1: on the limit;
    above: failing; inf: no static equilibrium), the largest of the deciding utilisation and
    the chatter spectral radius.

    The deciding utilisation is the fast checks' under a fast criterion, and under the
    certified one the nonlinear check's own, ``max (1 - P_min / P_static)`` over contacts (2
    where it fails), at the positions where it is largest at the first scenario (every position
    there): the fast checks' utilisation does not rank scenarios as the nonlinear check does
    (a softer contact lowers the linear lift-off ratio and raises the nonlinear separation: at
    pocket pass 1 the linear-ranked search missed 13 failing draws of 200). The pass setup
    and the linear checks do not depend on the spindle modes, so they are computed once per
    value of the other inputs; the spectral radius is computed with eigenvalues at the
    positions of largest radius at the first scenario. The deciding check of the worst
    scenarios looks at every position."""

    SPINDLE = tuple(i for i, n in enumerate(SEARCHED) if n.startswith("spindle"))

    def __init__(self, case: Case, k: int, applied_n, criterion: str, certified: bool = False):
        self.case, self.k, self.f, self.criterion = case, k, np.asarray(applied_n, float), criterion
        self.certified = certified
        self._linear: dict[Scenario, tuple] = {}
        self.positions: np.ndarray | None = None
        self.nonlinear_positions: list[int] | None = None

    def _structure_key(self, sc: Scenario) -> Scenario:
        f = list(sc.factors)
        for i in self.SPINDLE:
            f[i] = 1.0
        return replace(sc, factors=tuple(f))

    def _linear_part(self, sc: Scenario):
        from clampopt.checks.chatter.advice import dynamics_at

        key = self._structure_key(sc)
        if key not in self._linear:
            c = scenario_case(self.case, key)
            ev = PassEvaluator(c, self.k, self.criterion)
            try:
                m = ev(self.f, all_checks=False)
                dyn = dynamics_at(c, ev.setup, self.f) if self.case.analysis.chatter_decides else None
            except StaticInfeasibleError:
                m, dyn = None, None
            self._linear[key] = (ev.setup, m, dyn)
        return self._linear[key]

    def _separation(self, case: Case, setup) -> float:
        """The nonlinear check's utilisation at the screen's positions (2: it fails there)."""
        from clampopt.checks.nonlinear import simulate_nonlinear

        positions = self.nonlinear_positions or list(range(setup.n_positions))
        use = np.zeros(len(positions))
        for i, p in enumerate(positions):
            r = simulate_nonlinear(case, setup, p, self.f, stop_at_failure=True, stop_at_steady_state=True)
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.where(r.static_normal_force_n > 0, 1.0 - r.min_normal_force_n / r.static_normal_force_n, 0.0)
            use[i] = float(np.max(u)) if r.stable else 2.0
        if self.nonlinear_positions is None:
            self.nonlinear_positions = [positions[i] for i in np.argsort(-use, kind="stable")[:SCREEN_POSITIONS]]
        return float(use.max())

    def __call__(self, sc: Scenario) -> float:
        from clampopt.checks.chatter.deciding import PassChatter

        setup, m, dyn = self._linear_part(sc)
        if m is None or not m.statically_feasible:
            return float("inf")
        c = scenario_case(self.case, sc)
        score = self._separation(c, setup) if self.certified else float(m.utilization)
        if dyn is None:
            return score
        chatter = PassChatter(c, setup)
        if self.positions is None:
            v = chatter.check(dyn, exact=True)
            top = np.argsort(-np.asarray(v.spectral_radius))[:SCREEN_POSITIONS]
            self.positions = np.asarray(v.positions)[top]
            rho = v.max_spectral_radius
        else:
            rho = chatter.check(dyn, positions=self.positions, exact=True).max_spectral_radius
        return max(score, float(rho)) if np.isfinite(rho) else score


@dataclass
class WorstCase:
    """The worst-case search at one answer."""

    tried: list[Scenario]
    scores: np.ndarray  # fast score of each tried scenario
    checked: list[Scenario]  # those the deciding check ran at (worst first)
    failures: list[Scenario]  # those of them that fail (empty: all hold)
    worst: Scenario = field(default_factory=Scenario)  # highest fast score

    @property
    def failing(self) -> Scenario | None:
        """The worst failing scenario (None: every checked one holds)."""
        return self.failures[0] if self.failures else None


def worst_scenarios(case: Case, k: int, clamp_forces_n, holds, screen_criterion: str,
                    known: list[Scenario] = (), certified: bool = False, first_only: bool = False) -> WorstCase:
    """The worst-case search at ``clamp_forces_n`` (module docstring, step 3): ``holds(scenario,
    applied_forces)`` is the deciding check in that scenario; ``known`` scenarios are not tried
    again. Every failing one of the checked scenarios is returned (the next round adds them
    all); ``first_only``: stop at the first (a yes/no verification)."""
    uset = case.uncertainty
    applied = uset.applied_forces_n(clamp_forces_n)
    tried = [s for s in candidate_scenarios(uset) if s not in known]
    screen = Screen(case, k, applied, screen_criterion, certified)
    scores = np.array([screen(s) for s in tried])
    order = np.argsort(-scores, kind="stable")
    checked, failures = [], []
    for i in order[:CHECKED_PER_ROUND]:  # the worst three: every failing one joins the set
        checked.append(tried[i])
        if not holds(tried[i], applied):
            failures.append(tried[i])
            if first_only:
                break
    if not failures:  # then every scenario the screen puts near the limit, to the first failing one
        for i in order[CHECKED_PER_ROUND:]:
            if scores[i] < NEAR_LIMIT:
                break
            checked.append(tried[i])
            if not holds(tried[i], applied):
                failures.append(tried[i])
                break
    worst = tried[order[0]] if len(tried) else uset.worst_corner()
    return WorstCase(tried, scores, checked, failures, worst)


@dataclass
class RobustRecord:
    """What the robust search did for one pass (written under ``/optimize/robust``)."""

    scenarios: list[Scenario]  # the set the answer was certified on (worst corner first)
    rounds: int
    worst: Scenario  # the worst case found at the answer (highest fast score)
    worst_score: float
    tried: int  # scenarios tried by the worst-case searches
    checked: int  # deciding checks run by them
    verified: bool  # the last worst-case search found no failing scenario
    clamp_accuracy: np.ndarray
    message: str = ""
    infeasible: bool = False  # no clamp forces within the bounds hold over the set


def input_names(uset: UncertaintySet) -> list[str]:
    """The inputs that scatter, as the configuration names them."""
    names = ["friction_coefficient"] if uset.friction_range is not None else []
    if uset.cutting_scatter:
        names.append("cutting_coefficients")
    names += [SEARCHED[i] for i in uset.searched]
    if np.any(uset.clamp_accuracy):
        names.append("clamp_force_accuracy")
    return names
