"""Certified clamp forces (docs/model.md Section 8): the smallest ``||F_c||`` within the bounds
at which the nonlinear contact check (docs/model.md Section 7, check 4) holds at every
sampled tool position of the pass.

The nonlinear check is a time integration per position (~20 ms), so the search is built
around a boolean oracle ``holds(F)`` and the geometry of the problem rather than a swarm:

* **Rays.** Along a direction ``d`` (a unit vector in the positive orthant of clamp-force
  space) the check is, in practice, monotone in the scale ``s`` of ``F = s d``: more preload
  stiffens the Hertz contacts and raises the margin against separation. The holding scale
  ``s*(d)`` is found by bisection to a relative tolerance (``rel_tol``), bracketed by a
  force that fails and one that holds; ``||F|| = s`` since ``|d| = 1``.
* **Directions.** ``s*(d)`` is not unimodal (the pocket example has two branches: mostly
  C1 or mostly C2), so the search first scans directions spread over the feasible part of
  the orthant, then refines around the best by a pattern search on the sphere with a
  shrinking step. A direction is only bisected when it beats the incumbent: one check at
  ``(1 - rel_tol) B d`` decides that, and failing checks are cheap (below).
* **Active positions.** A failing candidate stops at the first position that fails, and the
  positions are tried in order of how recently they failed, so a failure costs about one
  integration. During the search a candidate "holds" when every *active* position holds —
  the positions that have failed so far (all positions are integrated, without early exit,
  at the first failing candidate). The answer is then confirmed at every sampled position;
  if a position outside the active set fails, it joins the set and the search resumes from
  the answer's direction, until the confirmation holds.
* **Whole newtons.** The answer is rounded up to whole newtons before it is confirmed, so
  the forces printed are the forces certified.
* **Minimality record.** The answer's scale is bracketed from below by a failing force
  within ``rel_tol``; in addition the force ``0.97 F`` is checked at every position and the
  position where it fails is recorded (``below_fails_at``). Should ``0.97 F`` hold (the
  check is not monotone along the ray), the search continues below it.

* **Continuation** (``local=True``, docs/model.md Section 8.5). A pass of a study starts
  from its neighbour's answer: the ray through it first, then the scan directions as a
  probe (each costs about one check when it does not beat the incumbent by ``rel_tol``: a
  branch switch needs a 1 % gain, a hysteresis against alternating), then the pattern
  search with a small first step. The answer is not trusted, and the caller runs the global
  search instead, when nothing holds, when the answer sits on an upper bound, or when the
  refinement (not the probe) moved it more than ``TRUST_RAD`` away from the start direction
  (:func:`local_fallback_reason`).

Works for any number of clamps (the direction set is a deterministic quasi-random point set
on the sphere for three or more clamps). Fast checks enter only as the starting direction
(``start_n``, e.g. the fast-criterion optimum); the final word is always the nonlinear check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from clampopt.checks.nonlinear import NonlinearPassResult
from clampopt.model.case import Case
from clampopt.model.response import PassSetup
from clampopt.registry import OPTIMIZERS
from clampopt.study.optimize import _finish
from clampopt.study.oracle import EvaluatorOracle, NonlinearOracle  # noqa: F401 (re-exported)


@dataclass
class CertifiedResult:
    """The certified minimum of one pass (``stable`` False: nothing holds within the bounds)."""

    clamp_forces_n: np.ndarray
    norm_n: float
    stable: bool
    certificate: NonlinearPassResult | None  # the full check at the answer
    failing_below_n: np.ndarray | None  # the nearest failing force found on the answer's ray
    below_scale: float  # 0.97
    below_fails_at: int  # position index where below_scale * answer fails (-1: not checked/none)
    directions: np.ndarray  # (n_dir, n_clamps) directions searched
    holding_norm_n: np.ndarray  # (n_dir,) holding norm found (inf: beaten by the incumbent or none)
    active_positions: np.ndarray
    history_clamp_forces_n: np.ndarray  # (n_improvements, n_clamps) incumbent after each improvement
    simulations: int
    wall_time_s: float
    message: str = ""
    extras: dict = field(default_factory=dict)


def _ray_range(d: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[float, float]:
    """Scales ``s`` for which ``s d`` lies within ``lower <= F <= upper``."""
    with np.errstate(divide="ignore"):
        s_a = float(np.max(np.where(d > 0, lower / d, np.where(lower > 0, np.inf, 0.0))))
        s_b = float(np.min(np.where(d > 0, upper / d, np.inf)))
    return s_a, s_b


def _bisect(holds, d, s_fail: float, s_hold: float, rel_tol: float) -> tuple[float, float]:
    """Geometric bisection between a failing and a holding scale; returns (fail, hold)."""
    while s_hold > s_fail * (1.0 + rel_tol):
        mid = math.sqrt(s_fail * s_hold)
        if not s_fail < mid < s_hold:  # adjacent floats: the bracket cannot shrink further
            break
        if holds(mid * d):
            s_hold = mid
        else:
            s_fail = mid
    return s_fail, s_hold


def halton(n: int, dim: int) -> np.ndarray:
    primes: list[int] = []
    k = 2
    while len(primes) < dim:  # the first ``dim`` primes (one base per clamp)
        if all(k % q for q in primes):
            primes.append(k)
        k += 1
    out = np.empty((n, dim))
    for j in range(dim):
        b = primes[j]
        for i in range(n):
            f, r, k = 1.0, 0.0, i + 1
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            out[i, j] = r
    return out


def scan_directions(n_clamps: int, lower: np.ndarray, upper: np.ndarray, count: int) -> np.ndarray:
    """Unit directions spread over the part of the positive orthant that meets the bounds box.

    Two clamps: ``count`` angles evenly spaced between the box's extreme rays. More: the
    box's corners along each axis and its diagonal, plus a Halton set of points of the box
    projected on the sphere (deterministic)."""
    if n_clamps == 1:
        return np.ones((1, 1))
    if n_clamps == 2:
        th_lo = math.atan2(lower[1], upper[0])
        th_hi = math.atan2(upper[1], lower[0])
        th = np.linspace(th_lo, th_hi, count + 2)[1:-1]
        return np.column_stack([np.cos(th), np.sin(th)])
    pts = [np.ones(n_clamps)]
    for j in range(n_clamps):
        p = lower.copy()
        p[j] = upper[j]
        pts.append(p)
    h = halton(max(count - len(pts), 0), n_clamps)
    pts += list(lower + h * (upper - lower))
    d = np.array(pts, float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _tangent_basis(d: np.ndarray) -> np.ndarray:
    """Orthonormal basis (n-1, n) of the plane perpendicular to ``d``."""
    q, _ = np.linalg.qr(np.column_stack([d, np.eye(len(d))]))
    return q[:, 1:len(d)].T


class RaySearch:
    """Minimum-norm point of ``{F in box : oracle holds at F}`` by rays (module docstring).

    ``oracle``: ``check(F, full=False) -> (holds, first failing position)`` on the active
    positions and ``confirm(F) -> result with .stable`` on all of them (a
    :class:`NonlinearOracle`, or any object with that interface)."""

    def __init__(self, oracle, lower_n, upper_n, rel_tol: float = 0.01, first_guess_n: float | None = None,
                 progress=None, label: str = "certified search"):
        self.oracle = oracle
        self.label = label  # of the progress lines: "ray search" under a fast criterion (nothing certified)
        self.lower = np.asarray(lower_n, float)
        self.upper = np.asarray(upper_n, float)
        self.rel_tol = max(float(rel_tol), 1e-6)  # a zero tolerance would bisect between adjacent floats
        self.first_guess = first_guess_n
        self.progress = progress
        self.down_factor = 0.8  # step down from a holding scale (continuation: closer, 0.95)
        self.best_s, self.best_d, self.best_fail = math.inf, None, None
        self.tried: list[np.ndarray] = []
        self.found: list[float] = []
        self.history: list[np.ndarray] = []  # the incumbent after each improvement

    def holds(self, f) -> bool:
        return self.oracle.check(f)[0]

    def _accept(self, d, s_hold: float, s_fail: float | None) -> float:
        if s_hold < self.best_s:
            self.best_s, self.best_d, self.best_fail = s_hold, d.copy(), s_fail
            self.history.append(s_hold * d)
            if self.progress:
                self.progress(f"{self.label}: |F| {s_hold:.0f} N along "
                              f"[{', '.join(f'{v:.3f}' for v in d)}]")
        return s_hold

    def _down(self, d, s_hold: float, s_a: float) -> float:
        """From a holding scale, step down by ``down_factor`` to a failing one, then bisect."""
        while True:
            s_next = max(self.down_factor * s_hold, s_a)
            if s_next >= s_hold:
                return self._accept(d, s_hold, None)
            if not self.holds(s_next * d):
                s_fail, s_hold = _bisect(self.holds, d, s_next, s_hold, self.rel_tol)
                return self._accept(d, s_hold, s_fail)
            s_hold = s_next

    def _up(self, d, s: float, s_b: float) -> float:
        """From a first scale, step up by 1.25 to a holding one (inf: none up to ``s_b``)."""
        s_fail = None
        while not self.holds(s * d):
            s_fail = s
            if s >= s_b:
                return math.inf
            s = min(1.25 * s, s_b)
        if s_fail is None:
            return self._down(d, s, _ray_range(d, self.lower, self.upper)[0])
        s_fail, s_hold = _bisect(self.holds, d, s_fail, s, self.rel_tol)
        return self._accept(d, s_hold, s_fail)

    def try_direction(self, d) -> float:
        """Holding scale along ``d`` if it beats the incumbent, else inf."""
        d = np.asarray(d, float)
        self.tried.append(d)
        s_a, s_b = _ray_range(d, self.lower, self.upper)
        if not s_a <= s_b:
            out = math.inf
        elif math.isfinite(self.best_s):
            s_test = min(self.best_s * (1.0 - self.rel_tol), s_b)  # per-clamp bounds: stay in the box
            out = self._down(d, s_test, s_a) if s_test >= s_a and self.holds(s_test * d) else math.inf
        else:
            out = self._up(d, min(max(self.first_guess or math.sqrt(s_a * s_b), s_a), s_b), s_b)
        self.found.append(out)
        return out

    def refine(self, step_rad: float, min_step_rad: float) -> None:
        """Pattern search on the sphere around the incumbent direction with a halving step."""
        while step_rad >= min_step_rad and self.best_d is not None:
            centre, s_centre = self.best_d, self.best_s
            moved = False
            for t in _tangent_basis(centre):
                for sign in (1.0, -1.0):
                    d = np.cos(step_rad) * centre + np.sin(step_rad) * sign * t
                    if np.any(d <= 0):
                        continue
                    self.try_direction(d / np.linalg.norm(d))
                    if self.best_s < s_centre:
                        moved = True
                        break
                if moved:
                    break
            if not moved:
                step_rad /= 2

    def polish(self, min_rel_step: float) -> None:
        """Coordinate moves in force space: lower one clamp force at a time (towards its
        lower bound, halving the step) while the oracle holds. Reaches minima on a face of
        the bounds box, where moves on the sphere stall at the face's edge."""
        if self.best_d is None:
            return
        f = self.best_s * self.best_d
        for j in range(len(f)):
            step = 0.5 * (f[j] - self.lower[j])
            while step > min_rel_step * self.best_s:
                g = f.copy()
                g[j] = max(f[j] - step, self.lower[j])
                if g[j] >= f[j]:  # on the lower bound already
                    break
                if self.holds(g):
                    f = g
                    self.best_s = float(np.linalg.norm(f))
                    self.best_d, self.best_fail = f / self.best_s, None
                    self.history.append(f.copy())
                else:
                    step /= 2

    def raise_along_best(self) -> bool:
        """After a failed confirmation: the holding scale along the same direction with the
        enlarged active set (False: nothing holds up to the bound)."""
        d = self.best_d
        s_b = _ray_range(d, self.lower, self.upper)[1]
        s = self.best_s
        self.best_s, self.best_d, self.best_fail = math.inf, None, None
        return math.isfinite(self._up(d, min(s * 1.15, s_b), s_b))

    def continue_below(self, scale: float) -> bool:
        """``scale`` times the answer holds everywhere: search further down the same ray, not
        below the bounds (False: the ray's lowest point in the bounds is the answer already)."""
        d = self.best_d
        s_a = _ray_range(d, self.lower, self.upper)[0]
        s = max(scale * self.best_s, s_a)
        if s >= self.best_s:
            return False
        self.best_s = math.inf
        self._down(d, s, s_a)
        return True

    def reset(self) -> None:
        """Forget the incumbent (after the active positions changed what holds)."""
        self.best_s, self.best_d, self.best_fail = math.inf, None, None


LOCAL_STEP_RAD = 0.02
"""First pattern-search step (rad) of a continued pass: a neighbour's answer is close."""
LOCAL_DOWN_FACTOR = 0.95
"""First step down along the start ray of a continued pass (neighbours differ by a few per cent)."""
TRUST_RAD = 0.15
"""A continued answer further than this (rad, 8.6 degrees) from its start direction is not
trusted: it left the neighbourhood where the neighbour's answer says where the minimum is."""


def _angle_rad(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.acos(min(max(c, -1.0), 1.0))


def local_fallback_reason(found_n, start_n, upper_n, trust_rad: float = TRUST_RAD, probed: bool = False) -> str:
    """Why a continued (local) answer ``found_n`` from ``start_n`` needs the global search
    ('' when it does not): nothing found, an upper bound reached, or the trust region left
    by the local refinement (``probed``: the answer came from the direction probe, which is
    the global scan, so it may lie anywhere)."""
    if found_n is None:
        return "nothing holds along the previous answer's direction or the probed directions within the bounds"
    f, up = np.asarray(found_n, float), np.asarray(upper_n, float)
    if np.any(f >= up * (1.0 - 1e-9)):
        return "the local answer sits on an upper bound"
    turned = _angle_rad(f, start_n)
    if turned > trust_rad and not probed:
        return (f"the local answer turned {math.degrees(turned):.1f} deg from the previous answer's direction "
                f"(trust region {math.degrees(trust_rad):.1f} deg)")
    return ""


def certify(case: Case, setup: PassSetup, lower_n, upper_n, start_n=None, rel_tol: float = 0.01,
            scan_count: int | None = None, min_step_rad: float = 0.004, below_scale: float = 0.97,
            progress=None, oracle=None, local: bool = False, **nonlinear_kwargs) -> CertifiedResult:
    """Minimum-norm clamp forces within ``lower_n <= F <= upper_n`` (per clamp) at which the
    nonlinear check holds at every sampled position of ``setup``'s pass (module docstring).

    ``start_n``: a first direction to try (e.g. the fast-criterion optimum). ``rel_tol``:
    relative width of the final failing/holding bracket along the answer's ray (below
    ``1 - below_scale`` so that the recorded check at ``below_scale`` is meaningful).
    ``min_step_rad``: the direction refinement stops below this angular step. ``oracle``:
    the check to certify against (default: :class:`NonlinearOracle` of this pass). ``local``:
    continuation from ``start_n`` (a neighbour's answer) without the direction scan; when
    :func:`local_fallback_reason` gives a reason, the result is not stable and carries it in
    ``extras['fallback']`` (the caller then runs the global search, with the same oracle)."""
    t0 = time.perf_counter()
    n = case.fixture.n_clamps
    lower = np.broadcast_to(np.asarray(lower_n, float), (n,)).copy()
    upper = np.broadcast_to(np.asarray(upper_n, float), (n,)).copy()
    oracle = oracle or NonlinearOracle(case, setup, **nonlinear_kwargs)
    start_ok = start_n is not None and np.all(np.asarray(start_n, float) > 0)
    local = bool(local and start_ok)
    scan = list(scan_directions(n, lower, upper, scan_count or (9 if n == 2 else 6 * n)))
    probe, scan = (scan, []) if local else ([], scan)
    guess = None
    if start_ok:
        guess = float(np.linalg.norm(start_n))
        scan.insert(0, np.asarray(start_n, float) / guess)
    search = RaySearch(oracle, lower, upper, rel_tol, guess, progress)
    if local:
        search.down_factor = LOCAL_DOWN_FACTOR
    for d in scan:
        search.try_direction(d)
    global_step = (0.5 * (math.atan2(upper[1], lower[0]) - math.atan2(lower[1], upper[0])) / (len(scan) or len(probe))
                   if n == 2 else 0.25)
    step0, probed = global_step, False
    if local:  # the neighbour's branch refined first, then the probe: is another branch better by rel_tol?
        search.refine(LOCAL_STEP_RAD, min_step_rad)
        search.polish(rel_tol / 4)
        before = search.best_s
        for d in probe:
            search.try_direction(d)
        probed = search.best_s < before
        step0 = global_step if probed else min_step_rad
    step = step0
    confirmed = None  # (forces, certificate, below position, failing force) last confirmed at every position
    for _round in range(8):
        if search.best_d is None:
            break
        search.refine(step, min_step_rad)
        search.polish(rel_tol / 4)
        # whole newtons, rounded up: the forces printed are the forces certified
        f = np.minimum(np.ceil(np.round(search.best_s * search.best_d, 6)), upper)
        certificate = oracle.confirm(f)
        if not certificate.stable:  # a position outside the active set fails (it joins it)
            step = max(step / 2, 4 * min_step_rad)
            if not search.raise_along_best():  # that ray no longer holds: scan the directions again
                if local:  # (a continued pass leaves that to the global search)
                    break
                search.reset()
                for d in scan:
                    search.try_direction(d)
                step = step0
            continue
        fail = None if search.best_fail is None else search.best_fail * search.best_d
        confirmed = (f, certificate, -1, fail)
        below = below_scale * f
        if np.any(below < lower):  # 0.97 x the answer leaves the bounds: recorded where it stands
            ok_below, at = oracle.check(below, full=True)
            confirmed = (f, certificate, -1 if ok_below else int(at), fail)
            break
        ok_below, at = oracle.check(below, full=True)
        if ok_below and search.continue_below(below_scale):  # not monotone along the ray
            continue
        confirmed = (f, certificate, -1 if ok_below else int(at), fail)
        break
    n_hist = len(search.history)
    args = (np.array(search.tried), np.array(search.found), np.array(sorted(oracle.order)),
            np.array(search.history).reshape(n_hist, n))
    if local:
        why = local_fallback_reason(None if confirmed is None else confirmed[0], start_n, upper, probed=probed)
        if why:
            f = upper.copy() if confirmed is None else confirmed[0]
            return CertifiedResult(f, float(np.linalg.norm(f)), False, None, None, below_scale, -1, *args,
                                   oracle.simulations, time.perf_counter() - t0, why, {"fallback": why})
    if confirmed is not None:
        f, certificate, below_at, fail = confirmed
        return CertifiedResult(f, float(np.linalg.norm(f)), True, certificate, fail,
                               below_scale, below_at, *args, oracle.simulations, time.perf_counter() - t0)
    f = upper.copy()
    certificate = oracle.confirm(f)
    if certificate.stable:  # the search found nothing smaller, but the bounds hold
        message = ("the search found no smaller holding forces; the upper bounds hold the nonlinear contact "
                   "check at every sampled position (not shown minimal)")
        return CertifiedResult(f, float(np.linalg.norm(f)), True, certificate, None, below_scale, -1,
                               *args, oracle.simulations, time.perf_counter() - t0, message)
    message = ("no clamp forces within the bounds hold the nonlinear contact check at every sampled "
               f"position (upper bounds {', '.join(f'{u:.0f}' for u in upper)} N)")
    capped = case.fixture.capped_clamps(f)
    if capped:
        message += "; actuator limit reached: " + ", ".join(capped)
    return CertifiedResult(f, float(np.linalg.norm(f)), False, certificate, None, below_scale, -1,
                           *args, oracle.simulations, time.perf_counter() - t0, message)


RAYS_LABEL = "ray search"  # the progress lines of the search under a fast criterion


def rays(evaluator, settings, progress=None, start_n=None):
    """The ray search of this module under the evaluator's (fast) criterion, within
    ``lower_bound_n <= F <= upper_bound_ceiling_n``: deterministic, and the search the
    certified criterion runs with the nonlinear check as its oracle.

    ``start_n`` (continuation): a local search from a neighbour's answer; when
    :func:`local_fallback_reason` gives a reason, the global search runs as well and the
    result's ``extras['fallback']`` says why."""
    t0 = time.perf_counter()
    start = evaluator.evaluations
    n = evaluator.case.fixture.n_clamps
    lower, upper = evaluator.case.fixture.clamp_bounds(settings.lower_bound_n, settings.upper_bound_ceiling_n)
    oracle = EvaluatorOracle(evaluator)
    why = ""
    if start_n is not None and np.all(np.asarray(start_n, float) > 0):
        d0 = np.asarray(start_n, float) / np.linalg.norm(start_n)
        search = RaySearch(oracle, lower, upper, settings.tolerance, float(np.linalg.norm(start_n)), progress,
                           RAYS_LABEL)
        search.down_factor = LOCAL_DOWN_FACTOR
        search.try_direction(d0)
        search.refine(LOCAL_STEP_RAD, 1e-3)
        search.polish(settings.tolerance / 4)
        before = search.best_s
        for d in scan_directions(n, lower, upper, 9 if n == 2 else 6 * n):  # the probe: another branch?
            search.try_direction(d)
        probed = search.best_s < before
        if probed:
            search.refine(LOCAL_STEP_RAD, 1e-3)
            search.polish(settings.tolerance / 4)
        found = search.best_s * search.best_d if search.best_d is not None else None
        why = local_fallback_reason(found, start_n, upper, probed=probed)
        if not why:
            return _rays_finish(evaluator, oracle, search, start, settings, t0, {"local": True})
        if progress:
            progress(f"continuation: {why}; global search")
    search = RaySearch(oracle, lower, upper, settings.tolerance, None, progress, RAYS_LABEL)
    scan = scan_directions(n, lower, upper, 9 if n == 2 else 6 * n)
    for d in scan:
        search.try_direction(d)
    step = 0.5 * (math.atan2(upper[1], lower[0]) - math.atan2(lower[1], upper[0])) / len(scan) if n == 2 else 0.25
    search.refine(step, 1e-3)
    search.polish(settings.tolerance / 4)
    return _rays_finish(evaluator, oracle, search, start, settings, t0, {"fallback": why} if why else {})


def _rays_finish(evaluator, oracle, search, start, settings, t0, extras):
    n = evaluator.case.fixture.n_clamps
    upper = evaluator.case.fixture.clamp_bounds(settings.lower_bound_n, settings.upper_bound_ceiling_n)[1]
    f = search.best_s * search.best_d if search.best_d is not None else upper.copy()
    best = oracle.confirm(f)
    hist = np.array(search.history).reshape(len(search.history), n) if search.history else f[None, :]
    res = _finish(evaluator, "rays", best, start, settings.upper_bound_ceiling_n,
                  list(np.linalg.norm(hist, axis=1)), list(hist), [True] * len(hist) if best.stable
                  else [False] * len(hist), t0, None)
    res.extras.update(extras)
    return res


OPTIMIZERS.register("rays", "deterministic ray search: direction scan, pattern search on the sphere, bisection "
                    "of the norm along each ray (clampopt.study.certify)")(rays)
