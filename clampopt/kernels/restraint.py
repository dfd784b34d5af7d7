"""Minimum load factor over the facets of the restraint set (docs/model.md Section 7,
check 3; the set is built in :mod:`clampopt.checks.restraint`).

Per group ``g`` (tool position) and facet ``r``: ``lambda_r = slack[r, g] /
max_t(-y_r . m[g, t])``, the group's margin ``min_r lambda_r`` over the facets that the
machining load pushes against (``max_t > tiny``), ``inf`` when there is none.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


class FacetLoads(NamedTuple):
    """Facets and loads of the minimum-ratio problem."""

    bound: np.ndarray  # (n_f, n_g) lower bound of lambda_r (inf: the facet cannot limit)
    slack: np.ndarray  # (n_f, n_g) facet offset minus the weight's push, >= 0
    normals: np.ndarray  # (n_f, 6) facet normals y_r
    loads: np.ndarray  # (n_g, n_t, 6) machining loads m[g, t] (scaled wrenches)
    tiny: float  # a push below this does not count


@njit(cache=True)
def bounded_min_ratio(fl):
    """min_r slack[r, g] / max_t(-y_r . m[g, t]) per group g, visiting facets in increasing
    order of their lower bound ``bound[r, g]`` and stopping once the bound reaches the best
    value found (exact branch and bound)."""
    bound, slack, y, m, tiny = fl.bound, fl.slack, fl.normals, fl.loads, fl.tiny
    n_f, n_g = bound.shape
    n_t = m.shape[1]
    out = np.full(n_g, np.inf)
    for g in range(n_g):
        order = np.argsort(bound[:, g])
        best = np.inf
        for idx in range(n_f):
            r = order[idx]
            if bound[r, g] >= best:
                break
            push = -np.inf
            for t in range(n_t):
                v = 0.0
                for j in range(6):
                    v -= y[r, j] * m[g, t, j]
                if v > push:
                    push = v
            if push > tiny:
                ratio = slack[r, g] / push
                if ratio < best:
                    best = ratio
        out[g] = best
    return out


@njit(cache=True)
def _bounded_min_ratio_tuple(fl):
    return bounded_min_ratio(FacetLoads(*fl))


def call_bounded_min_ratio(fl: FacetLoads) -> np.ndarray:
    """:func:`bounded_min_ratio` called from python, the bundle passed as a plain tuple
    (see :func:`clampopt.kernels.statics.call_barrier_solve`)."""
    return _bounded_min_ratio_tuple(tuple(fl))


def bounded_min_ratio_reference(fl: FacetLoads) -> np.ndarray:
    """Brute force: the ratio of every facet, minimised over the facets (numpy)."""
    push = np.max(-np.einsum("rj,gtj->rgt", fl.normals, fl.loads), axis=2)  # (n_f, n_g)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(push > fl.tiny, fl.slack / push, np.inf)
    return ratio.min(axis=0) if ratio.shape[0] else np.full(fl.slack.shape[1], np.inf)


# --------------------------------------------------------------------------- linear programme per instant

class InstantLP(NamedTuple):
    """The restraint LP of every instant in standard form (docs/model.md Section 7, check 3):
    ``max lambda`` s.t. ``A x + lambda m[g, t] = b[g]``, ``x >= 0``, ``lambda >= 0``.

    Rows: the six (scaled) wrench components, then one convexity row per clamp
    (``sum_k beta_jk = 1``). Columns of ``A``: locator friction-cone edges (force / scale),
    then each clamp's polygon vertices times its clamp force / scale."""

    a: np.ndarray  # (n_r, n_x) constraint matrix without the lambda column
    b: np.ndarray  # (n_g, n_r) right-hand sides (weight and P_min, scaled)
    loads: np.ndarray  # (n_g, n_t, n_r) lambda column per instant (machining wrench, scaled; 0 in convexity rows)
    tol: float  # pivot / feasibility tolerance (the problem is scaled to O(1))


@njit(cache=True)
def _pivot(t, row, col):
    n_col = t.shape[1]
    piv = t[row, col]
    for j in range(n_col):
        t[row, j] /= piv
    for i in range(t.shape[0]):
        f = t[i, col]
        if i != row and f != 0.0:
            for j in range(n_col):
                t[i, j] -= f * t[row, j]


@njit(cache=True)
def _simplex(t, basis, allowed, tol, max_iter, n_real=-1):
    """Minimise over a tableau ``t`` (last row: reduced costs, last column: rhs); columns
    with ``allowed`` False never enter. Dantzig's rule, Bland's after 50 pivots (no cycling).
    With ``n_real >= 0`` (phase 2) an artificial left basic at zero (columns from ``n_real``
    on; a rank-deficient ``A``) must stay zero: a row of one with a nonzero entry in the
    entering column blocks at ratio 0. Returns 0 optimal, 1 unbounded, 2 iteration limit."""
    n_r = t.shape[0] - 1
    n_col = t.shape[1] - 1
    for it in range(max_iter):
        e = -1
        best = -tol
        for j in range(n_col):
            if allowed[j] and t[n_r, j] < best:
                e = j
                if it < 50:
                    best = t[n_r, j]
                else:
                    break
        if e < 0:
            return 0
        leave = -1
        ratio = np.inf
        for i in range(n_r):
            if 0 <= n_real <= basis[i] and abs(t[i, e]) > tol:
                leave = i  # a zero-level artificial: degenerate pivot, it leaves at once
                break
            if t[i, e] > tol:
                r = t[i, -1] / t[i, e]
                if r < ratio - 1e-14 or (abs(r - ratio) <= 1e-14 and leave >= 0 and basis[i] < basis[leave]):
                    ratio = r
                    leave = i
        if leave < 0:
            return 1
        _pivot(t, leave, e)
        basis[leave] = e
    return 2


@njit(cache=True)
def _cold(a_full, b, tol):
    """Two-phase start: artificials on every row (rows flipped so that ``b >= 0``). Returns
    the tableau after phase 1, its basis and the row signs ``D`` (the artificial block of the
    tableau is ``B^-1 D``), or an empty basis when even ``lambda = 0`` is infeasible."""
    n_r, n_c = a_full.shape
    t = np.zeros((n_r + 1, n_c + n_r + 1))
    basis = np.empty(n_r, np.int64)
    signs = np.ones(n_r)
    for i in range(n_r):
        if b[i] < 0:
            signs[i] = -1.0
        t[i, :n_c] = signs[i] * a_full[i]
        t[i, n_c + i] = 1.0
        t[i, -1] = signs[i] * b[i]
        basis[i] = n_c + i
    for j in range(n_c):  # phase-1 reduced costs: -sum of rows
        t[n_r, j] = -np.sum(t[:n_r, j])
    t[n_r, -1] = -np.sum(t[:n_r, -1])
    allowed = np.ones(n_c + n_r, np.bool_)
    _simplex(t, basis, allowed, tol, 2000)
    infeas = 0.0
    for i in range(n_r):
        if basis[i] >= n_c:
            infeas += t[i, -1]
    if infeas > tol * max(1.0, np.abs(b).max()):
        return t, np.empty(0, np.int64), signs
    for i in range(n_r):  # drive zero-level artificials out where a real column allows
        if basis[i] >= n_c:
            for j in range(n_c):
                if abs(t[i, j]) > 1e3 * tol:
                    _pivot(t, i, j)
                    basis[i] = j
                    break
    return t, basis, signs


@njit(cache=True)
def _cost_row(t, basis, lam_col):
    """Phase-2 reduced costs of ``min -lambda``: ``c + t[p]`` with ``p`` lambda's row."""
    n_r = t.shape[0] - 1
    for j in range(t.shape[1]):
        t[n_r, j] = 0.0
    t[n_r, lam_col] = -1.0
    for i in range(n_r):
        if basis[i] == lam_col:
            for j in range(t.shape[1]):
                t[n_r, j] += t[i, j]


@njit(cache=True)
def _phase2(t, basis, n_c, tol, allowed):
    """Phase 2 of ``max lambda`` (lambda the last real column) from a feasible tableau;
    ``allowed``: the real columns (True) and the artificials (False). Returns (lambda,
    status)."""
    n_r = t.shape[0] - 1
    lam_col = n_c - 1
    _cost_row(t, basis, lam_col)
    status = _simplex(t, basis, allowed, tol, 2000, n_c)
    if status == 1:
        return np.inf, 1
    for i in range(n_r):
        if basis[i] == lam_col:
            return t[i, -1], status
    return 0.0, status


@njit(cache=True)
def _new_instant(t, basis, signs, a_lam, b, tol, new_rhs, w):
    """Carry the previous instant's optimal tableau over to this instant's lambda column
    ``a_lam``: its tableau entries ``B^-1 D a_lam`` replace the old column, which (when basic)
    is exchanged for the new one by one pivot; with ``new_rhs`` the right-hand side is
    recomputed as ``B^-1 D b``. False when the basis becomes singular or primal infeasible.
    ``w``: work, n_r."""
    n_r = t.shape[0] - 1
    n_c = t.shape[1] - 1 - n_r
    lam_col = n_c - 1
    rhs_col = t.shape[1] - 1
    for i in range(n_r):  # w = B^-1 D a_lam (and B^-1 D b): the artificial block is B^-1 D
        v = 0.0
        vb = 0.0
        for k in range(n_r):
            v += t[i, n_c + k] * (signs[k] * a_lam[k])
            vb += t[i, n_c + k] * (signs[k] * b[k])
        w[i] = v
        if new_rhs:
            t[i, rhs_col] = vb
    p = -1
    for i in range(n_r):
        if basis[i] == lam_col:
            p = i
        elif basis[i] >= n_c and (abs(w[i]) > tol or abs(t[i, rhs_col]) > tol):
            return False  # a zero-level artificial would carry load or weight: start afresh
    if p < 0:
        t[:n_r, lam_col] = w
    else:
        if w[p] < 1e-9:  # the dual ray does not bound the new load: start afresh
            return False
        # old lambda column is the unit vector e_p; pivoting the new one in at row p
        piv = w[p]
        n_col = t.shape[1]
        for i in range(n_r):
            f = w[i] / piv
            if i != p and f != 0.0:
                for j in range(n_col):
                    t[i, j] -= f * t[p, j]
        for j in range(n_col):
            t[p, j] /= piv
        t[:n_r, lam_col] = 0.0
        t[p, lam_col] = 1.0
    return _dual_simplex(t, basis, n_c, tol, 500)


@njit(cache=True)
def _dual_simplex(t, basis, n_c, tol, max_iter):
    """Restore primal feasibility of a dual-feasible tableau (the basis of the previous
    instant with the new lambda column: its dual ray still satisfies ``A^T y >= 0``, only its
    scale changes), phase-2 costs. False when it fails (the caller starts afresh)."""
    n_r = t.shape[0] - 1
    lam_col = n_c - 1
    _cost_row(t, basis, lam_col)
    for j in range(n_c):
        if t[n_r, j] < -1e-7:  # not dual feasible after all
            return _primal_feasible(t, tol)
    for _ in range(max_iter):
        r = -1
        worst = -tol
        for i in range(n_r):
            if t[i, -1] < worst:
                worst = t[i, -1]
                r = i
        if r < 0:
            return True
        e = -1
        ratio = np.inf
        for j in range(n_c):
            if t[r, j] < -tol:
                q = max(t[n_r, j], 0.0) / -t[r, j]
                if q < ratio:
                    ratio = q
                    e = j
        if e < 0:
            return False
        _pivot(t, r, e)
        basis[r] = e
    return False


@njit(cache=True)
def _primal_feasible(t, tol):
    for i in range(t.shape[0] - 1):
        if t[i, -1] < -tol:
            return False
    return True


@njit(cache=True)
def _solve_at(t, basis, signs, ok, a_full, col, b, tol, new_rhs, w, allowed):
    """The LP ``max lambda: A x + lambda col = b`` warm-started from the tableau ``t`` when
    ``ok`` (:func:`_new_instant`), else cold (:func:`_cold`). Returns the tableau, basis,
    signs, the simplex status (0 optimal, 1 unbounded: either leaves a primal-feasible tableau
    to start the next solve from; -1 cold start infeasible) and ``lambda`` (``-inf``: ``b``
    itself is infeasible)."""
    n_x = a_full.shape[1] - 1
    a_full[:, n_x] = col
    if ok:
        ok = _new_instant(t, basis, signs, col, b, tol, new_rhs, w)
    if not ok:
        t, basis, signs = _cold(a_full, b, tol)
        if basis.shape[0] == 0:
            return t, basis, signs, -1, -np.inf
    lam, status = _phase2(t, basis, n_x + 1, tol, allowed)
    return t, basis, signs, status, lam


@njit(cache=True)
def _ray_bounds(t, basis, signs, col):
    """Whether the optimal tableau's dual ray bounds a new lambda column ``col`` (the test of
    :func:`_new_instant`; True when lambda is not basic)."""
    n_r = t.shape[0] - 1
    n_c = t.shape[1] - 1 - n_r
    for p in range(n_r):
        if basis[p] == n_c - 1:
            v = 0.0
            for k in range(n_r):
                v += t[p, n_c + k] * (signs[k] * col[k])
            return v >= 1e-9
    return True


@njit(cache=True)
def _warm_start_for(t, basis, signs, ok, col, dir_t, dir_basis, dir_signs, dir_ok):
    """The tableau to warm-start a solve with lambda column ``col`` from: the current one when
    its dual ray bounds ``col``, else a copy of a direction tableau whose ray does (cheaper
    than the cold start the current one would need). Returns (t, basis, signs, ok, new_rhs)."""
    if not ok or _ray_bounds(t, basis, signs, col):
        return t, basis, signs, ok, False
    for d in range(dir_t.shape[0]):
        if dir_ok[d] and _ray_bounds(dir_t[d], dir_basis[d], dir_signs[d], col):
            return dir_t[d].copy(), dir_basis[d].copy(), dir_signs[d].copy(), True, True
    return t, basis, signs, ok, False


@njit(cache=True)
def _tighten(gb, solved, m_g, s, lam_s, gam_up, gam_down):
    """Lower the upper bounds ``gb[t]`` of the gauge ``gamma(-m_t) = 1 / lambda(t)`` with the
    solved instant ``s`` (see :func:`instant_lp_min`)."""
    if not lam_s > 0.0:
        return
    inv = 0.0 if lam_s == np.inf else 1.0 / lam_s
    for tt in range(m_g.shape[0]):
        if solved[tt]:
            continue
        v = inv
        for i in range(6):
            d = m_g[s, i] - m_g[tt, i]  # component i of (-m_t) - (-m_s)
            if d > 0.0:
                v += d * gam_up[i]
            elif d < 0.0:
                v -= d * gam_down[i]
        if v < gb[tt]:
            gb[tt] = v


@njit(cache=True)
def instant_lp_min(lp, prune=True, counts=None):
    """min over each group's instants of the restraint LP's optimum ``lambda`` (n_g,),
    warm-started from the previous solve's optimal tableau (:func:`_new_instant`, also
    across groups: only the right-hand side changes), a cold two-phase start when it does not
    fit and after every ``refresh`` solves (clears the rounding the pivots accumulate);
    ``inf`` unbounded, ``-inf`` when the weight alone cannot be held.

    ``prune``: instants that cannot hold the minimum are not solved (an exact bound: the same
    minimum to round-off). ``lambda(t) = max{lambda: b + lambda v in K}`` for ``v = -m_t``
    and the convex cone ``K = {A x, x >= 0}`` (over the wrench and the polygon-weight rows),
    so ``1 / lambda`` is the gauge ``gamma`` of the convex set ``K - b``, which is sublinear
    (Rockafellar, Convex Analysis, Thm. 4.5): from a solved instant ``s``, ``gamma(v_t) <=
    gamma(v_s) + sum_i |v_t - v_s|_i gamma(sign_i e_i)`` with the gauges of the twelve wrench
    directions ``+-e_i``. These are solved for one group's weight ``b_ref`` and carried to the
    next groups' (by convexity, ``gamma_b(u) <= gamma_ref(u) / (1 - gamma_ref(b - b_ref))``),
    solved afresh once that factor passes 2. An instant whose bound ``1 / gamma`` is at least
    the least ``lambda`` found is skipped; the first instant solved is the largest load, the
    rest follow in time order (neighbours warm-start each other). Measured on the pocket's
    pass 1 (21 x 64 instants, a random candidate): 509 programmes solved instead of 1344
    (docs/performance.md). The bound needs the load to be zero in the convexity rows (as
    :meth:`~clampopt.checks.restraint.LinearRestraint.programme` builds it; otherwise every
    instant is solved); a group whose convexity rows of ``b`` differ from the reference's gets
    its own direction gauges. ``counts`` (optional, int64 (1,)): the programmes solved are
    added to ``counts[0]``."""
    refresh = 256
    a, b_all, m, tol = lp.a, lp.b, lp.loads, lp.tol
    n_r, n_x = a.shape
    n_g, n_t = m.shape[0], m.shape[1]
    a_full = np.empty((n_r, n_x + 1))
    a_full[:, :n_x] = a
    out = np.full(n_g, np.inf)
    ok = False
    t = np.zeros((1, 1))
    basis = np.empty(0, np.int64)
    signs = np.ones(n_r)
    w = np.zeros(n_r)
    allowed = np.zeros(n_x + 1 + n_r, np.bool_)
    allowed[:n_x + 1] = True
    col = np.zeros(n_r)
    gam_up = np.zeros(6)
    gam_down = np.zeros(6)
    gb = np.empty(n_t)
    solved = np.zeros(n_t, np.bool_)
    n_solved = 0
    dir_t = np.zeros((12, n_r + 1, n_x + 1 + n_r + 1))
    dir_basis = np.zeros((12, n_r), np.int64)
    dir_signs = np.ones((12, n_r))
    dir_ok = np.zeros(12, np.bool_)
    dir_solves = np.zeros(12, np.int64)
    have_ref = False
    b_ref = np.zeros(n_r)
    ref_up = np.zeros(6)
    ref_down = np.zeros(6)
    if prune and n_r >= 6:  # the bound covers the six wrench rows only
        for g in range(n_g):
            for tt in range(n_t):
                for i in range(6, n_r):
                    if m[g, tt, i] != 0.0:
                        prune = False
    else:
        prune = False
    for g in range(n_g):
        b = b_all[g].copy()
        m_g = m[g]
        if n_t == 0:
            continue
        if not prune:
            for tt in range(n_t):
                t, basis, signs, status, lam = _solve_at(t, basis, signs, ok, a_full, m_g[tt], b, tol, tt == 0, w,
                                                         allowed)
                n_solved += 1
                ok = status == 0 and n_solved % refresh != 0
                if lam < out[g]:
                    out[g] = lam
                if lam == -np.inf:
                    break
            continue
        first, big = 0, -1.0
        for tt in range(n_t):
            v = 0.0
            for i in range(6):
                v += m_g[tt, i] * m_g[tt, i]
            if v > big:
                first, big = tt, v
        t, basis, signs, ok, _ = _warm_start_for(t, basis, signs, ok, m_g[first], dir_t, dir_basis, dir_signs,
                                                 dir_ok)
        t, basis, signs, status, best = _solve_at(t, basis, signs, ok, a_full, m_g[first], b, tol, True, w, allowed)
        n_solved += 1
        ok = status == 0 and n_solved % refresh != 0
        if not best > 0.0 or n_t == 1:  # -inf (the weight alone), 0 (lambda >= 0 always) or one instant
            out[g] = best
            continue
        shift = 0.0  # gamma_ref(b - b_ref) bounded by the reference's direction gauges
        if have_ref:
            for i in range(6):
                d = b[i] - b_ref[i]
                if d > 0.0:
                    shift += d * ref_up[i]
                elif d < 0.0:
                    shift -= d * ref_down[i]
            for i in range(6, n_r):
                if b[i] != b_ref[i]:
                    shift = np.inf  # no gauge along the convexity rows: solve the directions afresh
        if not (have_ref and shift < 0.5):  # the direction gauges at this group's weight
            for i in range(6):  # (lambda column -u), each warm from its own tableau
                for side in range(2):
                    d = 2 * i + side
                    col[:] = 0.0
                    col[i] = -1.0 if side == 0 else 1.0
                    td, bd, sd, status, lam = _solve_at(dir_t[d], dir_basis[d], dir_signs[d], dir_ok[d], a_full,
                                                        col, b, tol, True, w, allowed)
                    dir_solves[d] += 1
                    dir_ok[d] = (status == 0 or status == 1) and dir_solves[d] % refresh != 0
                    if dir_ok[d] and td.shape[0] == n_r + 1:
                        dir_t[d] = td
                        dir_basis[d] = bd
                        dir_signs[d] = sd
                    gam = 0.0 if lam == np.inf else (1.0 / lam if lam > 0.0 else np.inf)
                    if side == 0:
                        ref_up[i] = gam
                    else:
                        ref_down[i] = gam
            b_ref[:] = b
            have_ref = True
            shift = 0.0
        for i in range(6):  # gamma_b(u) <= gamma_ref(u) / (1 - gamma_ref(b - b_ref))
            gam_up[i] = ref_up[i] / (1.0 - shift)
            gam_down[i] = ref_down[i] / (1.0 - shift)
        gb[:] = np.inf
        solved[:] = False
        solved[first] = True
        _tighten(gb, solved, m_g, first, best, gam_up, gam_down)
        for step in range(1, n_t):  # in time order from the first (neighbours warm-start well)
            nxt = (first + step) % n_t
            if not best > 0.0:
                break
            if not gb[nxt] > (1.0 / best if best < np.inf else 0.0):
                continue  # lambda(nxt) >= 1 / gb[nxt] >= best: it cannot hold the minimum
            t, basis, signs, ok, new_rhs = _warm_start_for(t, basis, signs, ok, m_g[nxt], dir_t, dir_basis,
                                                           dir_signs, dir_ok)
            t, basis, signs, status, lam = _solve_at(t, basis, signs, ok, a_full, m_g[nxt], b, tol, new_rhs, w,
                                                     allowed)
            n_solved += 1
            ok = status == 0 and n_solved % refresh != 0
            solved[nxt] = True
            if lam < best:
                best = lam
            _tighten(gb, solved, m_g, nxt, lam, gam_up, gam_down)
        out[g] = best
    if counts is not None:
        counts[0] += n_solved + dir_solves.sum()
    return out


@njit(cache=True)
def _instant_lp_min_tuple(lp):
    return instant_lp_min(InstantLP(*lp))


def call_instant_lp_min(lp: InstantLP) -> np.ndarray:
    """:func:`instant_lp_min` called from python (the bundle passed as a plain tuple)."""
    return _instant_lp_min_tuple(tuple(lp))


def instant_lp_min_reference(lp: InstantLP) -> np.ndarray:
    """``scipy.optimize.linprog`` (HiGHS) at every instant, minimised over each group."""
    from scipy.optimize import linprog

    n_g, n_t = lp.loads.shape[:2]
    out = np.full(n_g, np.inf)
    n_x = lp.a.shape[1]
    c = np.zeros(n_x + 1)
    c[-1] = -1.0
    for g in range(n_g):
        for t in range(n_t):
            res = linprog(c, A_eq=np.column_stack([lp.a, lp.loads[g, t]]), b_eq=lp.b[g], bounds=(0, None),
                          method="highs")
            lam = np.inf if res.status == 3 else (-np.inf if res.status == 2 else -res.fun)
            out[g] = min(out[g], lam)
    return out
