"""Minimum clamping forces (docs/model.md Section 8, paper eqs. (25)-(27), Table 5).

Minimise ``||F_c||_2`` over ``L_b <= F_c <= U_b`` subject to the configured stability
criterion at every contact and every sampled instant of the pass. Constraint handling by
feasibility, with the criterion's lexicographic key (``Criterion.rank_key``): a stable
candidate beats an unstable one; stable ones rank by norm, unstable ones by how they fail,
then total violation. When no candidate is stable the upper bound grows (Table 5: "can be
updated during search") up to a ceiling before the search reports infeasibility.

Methods: ``pso`` (the paper's particle swarm) and ``grid`` (deterministic: a grid over the
bounds, refined around the best stable point until the step is below a tolerance).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from clampopt.checks.criteria import improved
from clampopt.checks.stability import Margins, PassEvaluator
from clampopt.io.schema import OptimizerSpec
from clampopt.registry import OPTIMIZERS


Settings = OptimizerSpec
"""Optimiser settings (Table 5): the schema's :class:`~clampopt.io.schema.OptimizerSpec` itself
(one field list, one set of defaults). ``Settings.from_spec(spec, **overrides)`` applies the
non-None overrides (command-line options) and re-validates (ValueError on bad bounds)."""


@dataclass
class OptimizeResult:
    """One optimisation run of one pass."""

    pass_index: int
    method: str
    criterion: str
    clamp_forces_n: np.ndarray
    norm_n: float
    stable: bool
    evaluations: int
    upper_bound_n: float
    history_gbest_norm_n: np.ndarray  # (n_iter,)
    history_gbest_clamp_forces_n: np.ndarray  # (n_iter, n_clamps)
    history_gbest_stable: np.ndarray  # (n_iter,)
    margins: Margins  # all checks at the optimum (or the least-violating candidate)
    wall_time_s: float
    seed: int
    message: str = ""
    extras: dict = field(default_factory=dict)


def better(evaluator: PassEvaluator, a: Margins, b: Margins | None) -> bool:
    """Whether ``a`` ranks before ``b`` under the evaluator's criterion (lexicographic key)."""
    return b is None or evaluator.rank_key(a) < evaluator.rank_key(b)


def inertia_weight(iteration: int, s: Settings) -> float:
    """w falls linearly from the start to the end value over max_iterations (Table 5)."""
    if s.max_iterations <= 1:
        return s.inertia_weight_start
    frac = min(iteration / (s.max_iterations - 1), 1.0)
    return s.inertia_weight_start + (s.inertia_weight_end - s.inertia_weight_start) * frac


def pso_step(x, v, pbest_x, gbest_x, w, c1, c2, rng, lower, upper):
    """Eqs. (26)-(27): v <- w v + c1 rand (pbest - x) + c2 Rand (gbest - x); x <- x + v.
    Positions are kept in the bounds (a particle that leaves stops on the bound, its velocity
    component zeroed)."""
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    v_new = w * v + c1 * r1 * (pbest_x - x) + c2 * r2 * (gbest_x - x)
    x_new = x + v_new
    out = (x_new < lower) | (x_new > upper)
    x_new = np.clip(x_new, lower, upper)
    v_new = np.where(out, 0.0, v_new)
    return x_new, v_new


Progress = Callable[[str], None]


def _evaluate(evaluator: PassEvaluator, x) -> list[Margins]:
    return evaluator.batch(x, all_checks=False)


def pso(evaluator: PassEvaluator, settings: Settings, progress: Progress | None = None) -> OptimizeResult:
    """The paper's particle swarm with feasibility ranking and upper-bound growth."""
    t0 = time.perf_counter()
    s = settings
    rng = np.random.default_rng([s.seed, evaluator.pass_index])
    fx = evaluator.case.fixture
    n_dim = fx.n_clamps
    lower = fx.clamp_bounds(s.lower_bound_n, s.upper_bound_n)[0]
    upper_n = s.upper_bound_n
    start_evals = evaluator.evaluations
    while True:
        upper = fx.clamp_bounds(s.lower_bound_n, upper_n)[1]
        x = lower + rng.random((s.particles, n_dim)) * (upper - lower)
        v = np.zeros_like(x)
        margins = _evaluate(evaluator, x)
        if any(m.stable for m in margins) or upper_n >= s.upper_bound_ceiling_n:
            break
        if progress:
            progress(f"no stable candidate up to {upper_n:.0f} N: upper bound grows to "
                     f"{min(upper_n * s.bound_growth_factor, s.upper_bound_ceiling_n):.0f} N")
        upper_n = min(upper_n * s.bound_growth_factor, s.upper_bound_ceiling_n)
    pbest = list(margins)
    pbest_x = x.copy()
    g = min(range(len(pbest)), key=lambda i: evaluator.rank_key(pbest[i]))
    gbest = pbest[g]
    hist_norm, hist_x, hist_stable = [], [], []
    stall = 0
    iteration = 0
    for iteration in range(s.max_iterations):
        w = inertia_weight(iteration, s)
        x, v = pso_step(x, v, pbest_x, gbest.clamp_forces_n, w, s.c1, s.c2, rng, lower, upper)
        margins = _evaluate(evaluator, x)
        previous = gbest
        for i, m in enumerate(margins):
            if better(evaluator, m, pbest[i]):
                pbest[i] = m
                pbest_x[i] = x[i]
            if better(evaluator, m, gbest):
                gbest = m
        hist_norm.append(float(np.linalg.norm(gbest.clamp_forces_n)))
        hist_x.append(gbest.clamp_forces_n.copy())
        hist_stable.append(gbest.stable)
        if progress:
            state = "stable" if gbest.stable else f"unstable (violation {gbest.violation:.3g})"
            progress(f"iteration {iteration + 1}: best |F| {hist_norm[-1]:.1f} N "
                     f"[{', '.join(f'{f:.0f}' for f in gbest.clamp_forces_n)}] {state}")
        progressed = improved(evaluator.rank_key(previous), evaluator.rank_key(gbest), s.tolerance)
        stall = 0 if progressed else stall + 1
        if stall >= s.stall_iterations:
            break
    return _finish(evaluator, "pso", gbest, start_evals, upper_n, hist_norm, hist_x, hist_stable, t0, s.seed)


def grid(evaluator: PassEvaluator, settings: Settings, progress: Progress | None = None) -> OptimizeResult:
    """Deterministic reference: a grid over the bounds, refined around the best stable point
    (box of +-1 grid step) until the step is below ``grid_tolerance_n``."""
    t0 = time.perf_counter()
    s = settings
    n_dim = evaluator.case.fixture.n_clamps
    if n_dim > 3:
        raise ValueError(f"the grid method handles up to three clamps ({n_dim} given); use pso")
    start_evals = evaluator.evaluations
    fx = evaluator.case.fixture
    lo = fx.clamp_bounds(s.lower_bound_n, s.upper_bound_n)[0]
    upper_n = s.upper_bound_n
    n = s.grid_points
    best = None
    while True:
        hi = fx.clamp_bounds(s.lower_bound_n, upper_n)[1]
        best = _grid_pass(evaluator, lo, hi, n, best)
        if best.stable or upper_n >= s.upper_bound_ceiling_n:
            break
        upper_n = min(upper_n * s.bound_growth_factor, s.upper_bound_ceiling_n)
        if progress:
            progress(f"no stable grid point: upper bound grows to {upper_n:.0f} N")
    hist_norm, hist_x, hist_stable = [], [], []
    top = fx.clamp_bounds(s.lower_bound_n, upper_n)[1]
    box_lo, box_hi = lo.copy(), top.copy()
    step = (box_hi - box_lo) / (n - 1)
    while best.stable and np.max(step) > s.grid_tolerance_n:
        c = best.clamp_forces_n
        box_lo = np.maximum(c - step, lo)
        box_hi = np.minimum(c + step, top)
        best = _grid_pass(evaluator, box_lo, box_hi, n, best)
        step = (box_hi - box_lo) / (n - 1)
        hist_norm.append(float(np.linalg.norm(best.clamp_forces_n)))
        hist_x.append(best.clamp_forces_n.copy())
        hist_stable.append(best.stable)
        if progress:
            progress(f"refinement: step {np.max(step):.2f} N, best |F| {hist_norm[-1]:.1f} N")
    if not hist_norm:
        hist_norm, hist_x, hist_stable = [float(np.linalg.norm(best.clamp_forces_n))], [best.clamp_forces_n], [best.stable]
    return _finish(evaluator, "grid", best, start_evals, upper_n, hist_norm, hist_x, hist_stable, t0, None)


def _grid_pass(evaluator, lo, hi, n, best):
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
    for m in _evaluate(evaluator, pts):
        if better(evaluator, m, best):
            best = m
    return best


def _finish(evaluator, method, best, start_evals, upper_n, hist_norm, hist_x, hist_stable, t0, seed):
    full = evaluator(best.clamp_forces_n, all_checks=True) if best.statically_feasible else best
    evals = evaluator.evaluations - start_evals
    msg = ""
    if not full.stable:
        msg = (f"no stable clamp forces up to the bound ceiling {upper_n:.0f} N: {full.limiting_check} at "
               f"{full.limiting_contact} cannot be satisfied; least-violating candidate "
               f"[{', '.join(f'{f:.0f}' for f in full.clamp_forces_n)}] N (violation {full.violation:.3g})")
        capped = evaluator.case.fixture.capped_clamps(full.clamp_forces_n)
        if capped:
            msg += "; actuator limit reached: " + ", ".join(capped)
    return OptimizeResult(
        pass_index=evaluator.pass_index, method=method, criterion=evaluator.criterion,
        clamp_forces_n=full.clamp_forces_n, norm_n=float(np.linalg.norm(full.clamp_forces_n)), stable=full.stable,
        evaluations=evals, upper_bound_n=upper_n, history_gbest_norm_n=np.array(hist_norm),
        history_gbest_clamp_forces_n=np.array(hist_x).reshape(len(hist_norm), -1),
        history_gbest_stable=np.array(hist_stable, bool), margins=full,
        wall_time_s=time.perf_counter() - t0, seed=seed if seed is not None else -1, message=msg)


OPTIMIZERS.register("pso", "the paper's particle swarm (eqs. 26-27, Table 5)")(pso)
OPTIMIZERS.register("grid", "deterministic grid over the bounds, refined around the best point")(grid)


def optimize(evaluator: PassEvaluator, settings: Settings, method: str | None = None,
             progress: Progress | None = None) -> OptimizeResult:
    """Run the optimiser ``method`` (a name in :data:`clampopt.registry.OPTIMIZERS`; default
    ``settings.method``) on one pass (:func:`with_chatter_rounds`)."""
    return with_chatter_rounds(evaluator, lambda: OPTIMIZERS.get(method or settings.method)(evaluator, settings,
                                                                                             progress), progress)


CHATTER_ROUNDS = 4
"""Searches at most per pass: without chatter in the inner loop, then with it (and again while
the answer chatters only at positions the search did not check)."""


def with_chatter_rounds(evaluator: PassEvaluator, search: Callable[[], OptimizeResult],
                        progress: Progress | None = None) -> OptimizeResult:
    """Chatter as a lazy constraint (docs/model.md Section 7, check 5): ``search()`` without
    chatter in the inner loop first; its answer is evaluated with every check, chatter at every
    position that cuts. A chatter-free answer is the answer (the constraint only removes
    candidates, and it holds at the minimum found without it). An answer that chatters makes
    the search run again with chatter in the inner loop at the active positions (the failing
    ones have joined them), and again while the answer chatters only at positions the search
    did not check. At most :data:`CHATTER_ROUNDS` searches. A screen is never escalated."""
    res = search()
    if getattr(evaluator, "screen", False) or not evaluator.case.analysis.chatter_decides:
        return res
    before: set = set()
    for _ in range(CHATTER_ROUNDS - 1):
        m = res.margins
        failing = set() if m.chatter is None else {int(p) for p in m.chatter.failing}
        if m.limiting_check != "chatter" or not failing:
            return res
        if evaluator.chatter_in_search and failing & before:  # the search saw it fail: nothing cures it
            return res
        if progress:
            progress(f"the answer chatters at positions {sorted(failing)}: searching again with chatter deciding "
                     "in the search")
        evaluator.chatter_in_search = True
        before = set(evaluator.chatter.active)
        res = search()
    return res
