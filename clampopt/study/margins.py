"""How far an answer is from failing (docs/robustness.md, docs/model.md 8.7), under the
deciding criterion on the nominal inputs:

* the **cutting-force factor**: the largest ``s`` with the check holding when every cutting
  coefficient is ``s k_c`` (the cutting force grows by ``s``), bracketed to
  :data:`REL_TOL` (at most :data:`MAX_FACTOR`): from 1 outward in doubling steps
  (:func:`_walk`), then bisected;
* the **clamp-drop factor**: the smallest ``s`` with the check holding at ``s F`` (so the
  clamps may lose ``1 - s`` of their force), to the same tolerance;
* the chatter margin (the spectral radius and ``a_p / a_lim``, computed with the answer);
* the **sensitivity** of the answer to each input: ``(d ||F*|| / ||F*||) / (d theta / theta)``
  from a :data:`STEP` (10 %) rise of the input, as the change of the holding scale along the
  answer's ray. For a smooth active constraint ``g(F, theta) = 0`` at the minimum-norm
  answer, ``d||F*||/d theta = -g_theta / (d . grad_F g)`` (the envelope theorem: the
  direction's own change is of second order), which is the ray's ``ds/d theta``; at a kink
  between two branches it bounds the rise.

The holding scale is assumed monotone along the ray between the bracket's ends (the search
itself does not assume it: docs/model.md 8.4); each figure is the bracket's holding end. The
brackets' nonlinear checks stop at the periodic steady state (docs/model.md 7.5, early exits):
a figure, not a certificate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from clampopt.model.case import Case
from clampopt.model.uncertainty import SEARCHED, Scenario
from clampopt.study.robust import DecidingCheck

#: relative width of every bracket
REL_TOL = 0.01
#: the cutting force is grown up to this factor at most
MAX_FACTOR = 8.0
#: relative rise of an input for its sensitivity
STEP = 0.10
#: a holding scale is searched up to this factor of the clamp forces (above: inf, "holds at no
#: force": e.g. a spindle mode moved onto a lobe that chatters whatever the clamping)
HOLDING_SCALE_MAX = 20.0
#: the inputs a sensitivity is given for (configuration names)
SENSITIVITY_INPUTS = ("friction_coefficient", "cutting_coefficients", *SEARCHED)


@dataclass
class AnswerMargins:
    """The margins of one answer (``/optimize/margins``)."""

    criterion: str
    cutting_force_factor: float  # the check holds up to this growth of the cutting force
    cutting_force_capped: bool  # it holds at MAX_FACTOR (the factor is at least that)
    clamp_drop_factor: float  # it holds down to this fraction of the clamp forces
    sensitivity: dict[str, float] = field(default_factory=dict)  # % of ||F*|| per % of the input
    checks: int = 0
    wall_time_s: float = 0.0

    def most_sensitive(self) -> tuple[str, float] | None:
        if not self.sensitivity:
            return None
        name = max(self.sensitivity, key=lambda n: abs(self.sensitivity[n]))
        return name, self.sensitivity[name]

    def lines(self) -> list[str]:
        cut = (f">= {self.cutting_force_factor:.2f}" if self.cutting_force_capped
               else f"{self.cutting_force_factor:.3f}")
        out = [f"margins ({self.criterion}, nominal inputs, {100 * REL_TOL:g} % brackets): cutting force may grow "
               f"x{cut}, clamp forces may drop to x{self.clamp_drop_factor:.3f} "
               f"({100 * (1 - self.clamp_drop_factor):.1f} %)"]
        if self.sensitivity:
            ranked = sorted(self.sensitivity.items(), key=lambda kv: -abs(kv[1]))
            out.append("sensitivity of ||F|| (% per % of the input): "
                       + ", ".join(f"{n} {v:+.2f}" if np.isfinite(v) else
                                   f"{n}: +{100 * STEP:g} % holds at no force up to x{HOLDING_SCALE_MAX:g}"
                                   for n, v in ranked))
        return out


def _bracket(holds_at, lo: float, hi: float, rising: bool) -> float:
    """The holding end of a bracket of relative width REL_TOL of the boundary of ``holds_at``
    in [lo, hi]: ``rising`` (holds below the boundary) gives the largest holding value,
    else the smallest. The ends are taken as they are given (their verdicts are known)."""
    while hi / lo > 1 + REL_TOL:
        mid = float(np.sqrt(lo * hi))
        if holds_at(mid) == rising:
            lo = mid
        else:
            hi = mid
    return lo if rising else hi


#: steps of a walk with the verdict unchanged before the walk's limit is looked at
PROBE_AFTER = 3


def _walk(holds_at, start_holds: bool, up: bool, limit: float, probe: bool = False) -> tuple[float, float | None]:
    """From 1 (where ``holds_at`` is ``start_holds``) outward, up or down, in steps whose
    excess doubles from :data:`REL_TOL` (``1.01, 1.02, 1.04, ...`` or their reciprocals), to
    ``limit`` at most: ``(a, b)``, the last value with the verdict of 1 and the first with the
    other, or ``(limit, None)`` when the verdict never changes. An answer that is its own
    minimum has its boundary within 1 %: one check finds it, where a bracket from 0.8-1.25
    (or 1-8) takes 7-8. ``probe``: after :data:`PROBE_AFTER` steps with the verdict of 1 the
    limit is checked: the same verdict there ends the walk (the verdict monotone along the walk,
    the module's assumption), the other lets it go on, the limit's verdict kept (a spindle mode
    moved onto a lobe fails at every clamp scale: 4 checks instead of 12). Only the holding
    scale's walk up from a failing start probes: the other walks almost always change verdict
    before their limit, where a probe is one check more."""
    prev, excess, steps, at_limit = 1.0, REL_TOL, 0, None
    while True:
        x = min(1.0 + excess, limit) if up else max(1.0 / (1.0 + excess), limit)
        verdict = at_limit if x == limit and at_limit is not None else holds_at(x)
        if verdict != start_holds:
            return prev, x
        if x == limit:
            return x, None
        prev, excess, steps = x, 2.0 * excess, steps + 1
        if probe and steps == PROBE_AFTER and at_limit is None:
            at_limit = holds_at(limit)
            if at_limit == start_holds:
                return limit, None


def _holding_scale(holds, sc: Scenario, f: np.ndarray, holds_at_one: bool | None = None,
                   probe: bool = False) -> float:
    """The smallest scale ``s`` with ``holds(sc, s F)``, to :data:`REL_TOL` (inf above
    :data:`HOLDING_SCALE_MAX`, 0.05 when it holds down to there); ``holds_at_one``: the verdict
    at ``s = 1`` if known; ``probe``: the walk up from a failing start looks at its limit
    (:func:`_walk`), for a verdict monotone in the scale: not under ``contact_yield: enforce``,
    where a large scale fails again (the contacts yield)."""
    holds_at = lambda s: holds(sc, s * f)  # noqa: E731
    one = holds_at(1.0) if holds_at_one is None else holds_at_one
    if one:  # down to the first failing scale
        a, b = _walk(holds_at, True, up=False, limit=0.05)
        return a if b is None else _bracket(holds_at, b, a, rising=False)
    a, b = _walk(holds_at, False, up=True, limit=HOLDING_SCALE_MAX, probe=probe)
    return float("inf") if b is None else _bracket(holds_at, a, b, rising=False)


def sensitivity_scenario(case: Case, name: str) -> Scenario | None:
    """The nominal scenario with input ``name`` raised by :data:`STEP` (None: the input does
    not apply, e.g. the friction of a fixture without contacts that slip)."""
    if name == "friction_coefficient":
        mu = case.fixture.laws.friction_coefficient
        if not np.allclose(mu, mu[0]):
            return None  # contacts with different coefficients: no single value to raise
        return Scenario(friction_coefficient=float(mu[0]) * (1 + STEP))
    if name == "cutting_coefficients":
        return Scenario(cutting_factor=1 + STEP)
    i = SEARCHED.index(name)
    if name.startswith("spindle") and not case.spindle:
        return None
    f = np.ones(len(SEARCHED))
    f[i] = 1 + STEP
    return Scenario(factors=tuple(f))


def answer_margins(case: Case, k: int, clamp_forces_n, criterion: str, certified: bool,
                   sensitivity: bool = True, active_positions=None, certificate_holds: bool = False) -> AnswerMargins:
    """The margins of ``clamp_forces_n`` for pass ``k`` (module docstring). Under the certified
    criterion ``active_positions`` (those that failed during the answer's search, where its
    limit is) make the sensitivities cheap: their brackets are searched on those positions
    only (a derivative estimate, not a certificate), and under a fast one with its chatter
    check where chatter has failed during the brackets (not confirmed at every position); the
    two factors are bracketed with the check at every position. ``certificate_holds``: the
    answer's certificate (the full check on the nominal inputs) holds at ``clamp_forces_n``,
    so the checks there (the first one, and the confirmations of factors of exactly 1) are
    not integrated again."""
    t0 = time.perf_counter()
    holds = DecidingCheck(case, k, criterion, certified, active_positions, steady_exit=True)
    f = np.asarray(clamp_forces_n, float)
    nominal = Scenario()
    if certificate_holds:
        holds.known_to_hold(nominal, f)
    if not holds(nominal, f, full=True):
        return AnswerMargins(criterion, float("nan"), False, float("nan"), {}, holds.calls,
                             time.perf_counter() - t0)
    full = certified  # the two factors at every position; the sensitivities on the active ones
    cut = lambda s: holds(Scenario(cutting_factor=s), f, full=full)  # noqa: E731

    def cutting_factor() -> float:
        a, b = _walk(cut, True, up=True, limit=MAX_FACTOR)
        return a if b is None else _bracket(cut, a, b, rising=True)

    factor = holds.confirmed(cutting_factor, lambda v: (Scenario(cutting_factor=v), f))
    capped = bool(factor >= MAX_FACTOR)
    s0 = holds.confirmed(lambda: _holding_scale(lambda sc, g: holds(sc, g, full=full), nominal, f, True),
                         lambda v: (nominal, v * f))
    sens: dict[str, float] = {}
    probe = not case.fixture.enforce_yield  # the verdict monotone in the clamp scale (_holding_scale)
    if sensitivity and np.isfinite(s0):
        for name in SENSITIVITY_INPUTS:
            sc = sensitivity_scenario(case, name)
            if sc is None:
                continue
            if holds.active is not None or not certified:
                # a derivative, not a certificate: on the positions that decided the search (under a
                # fast criterion its chatter check at the positions that have failed it so far)
                s1 = _holding_scale(holds, sc, s0 * f, probe=probe)
            else:
                s1 = holds.confirmed(lambda: _holding_scale(holds, sc, s0 * f, probe=probe),  # noqa: B023
                                     lambda v: (sc, v * s0 * f))  # noqa: B023
            sens[name] = float((s1 - 1.0) / STEP) if np.isfinite(s1) else float("inf")
    return AnswerMargins(criterion, float(factor), bool(capped), float(s0), sens, holds.calls,
                         time.perf_counter() - t0)
