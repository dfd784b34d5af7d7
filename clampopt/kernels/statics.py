"""Log-barrier interior-point solver of the static clamping problem (docs/model.md
Section 3, paper eqs. (16)-(21); Boyd & Vandenberghe, Convex Optimization, Alg. 10.2, 11.1).

The centring objective is ``t Pi_c(x) + phi(x)`` with the complementary energy (16) of the
series contact springs, ``Pi_c = sum_i 3/5 kappa_i P_i^(5/3) + c_n,i P_i^2 / 2 +
sum_j Q_ji^2 (c0_i P_i^(-1/3) + c_j,i) / 2``, plus, for a flexible workpiece, its own
complementary energy ``x^T C x / 2 + c^T x`` (docs/model.md 3.5; ``C`` couples the contacts,
so the Hessian is full there), and the barrier ``phi`` of the friction cones
(19) (``-log(mu^2 P^2 - |Q|^2)``, or ``-log P`` (20) without friction) and of the yield
limit (21) (``-log(P_y - P)`` where enforced).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


class EnergyParams(NamedTuple):
    """Per-contact constants of the centring objective, arrays of n_c."""

    kappa: np.ndarray  # normal power-law compliance (Hertz; 0: linear law), m / N^(2/3)
    cn: np.ndarray  # normal linear compliance, m / N
    c0: np.ndarray  # tangential power-law compliance (Mindlin; 0: linear law), m / N^(2/3)
    c1x: np.ndarray  # tangential linear compliance along x_i, m / N
    c1y: np.ndarray  # along y_i
    mu2: np.ndarray  # squared friction coefficient
    cone: np.ndarray  # bool: the contact has a friction cone (mu > 0)
    cap: np.ndarray  # yield force P_y where enforced, inf elsewhere
    flex: np.ndarray  # (3 n_c, 3 n_c) workpiece compliance between contacts, local frames, m/N ((0, 0): rigid)
    flex_lin: np.ndarray  # (3 n_c,) its coupling to the weight, m ((0,): rigid)


class BarrierSchedule(NamedTuple):
    """Barrier weights of the outer iteration and the Newton step budget."""

    t0: float  # first barrier weight
    t_final: float  # last barrier weight (duality gap theta / t_final)
    warm_ratio: float  # the centred point at t_final * warm_ratio is kept for warm starts
    t_factor: float  # weight growth per outer iteration
    max_newton: int


@njit(cache=True)
def centring_value(x, t, e):
    """t Pi_c(x) + phi(x) for local forces x (n_c, 3) = (Q_x, Q_y, P), or inf outside the
    barrier's domain."""
    f = 0.0
    phi = 0.0
    for i in range(x.shape[0]):
        qx, qy, p = x[i, 0], x[i, 1], x[i, 2]
        if p <= 0.0:
            return np.inf
        p13 = np.cbrt(p)
        f += (0.6 * e.kappa[i] * p * p13 * p13 + 0.5 * e.cn[i] * p * p
              + 0.5 * (qx * qx * (e.c0[i] / p13 + e.c1x[i]) + qy * qy * (e.c0[i] / p13 + e.c1y[i])))
        if e.cone[i]:
            sv = e.mu2[i] * p * p - qx * qx - qy * qy
            if sv <= 0.0:
                return np.inf
            phi -= np.log(sv)
        else:
            phi -= np.log(p)
        if np.isfinite(e.cap[i]):
            if p >= e.cap[i]:
                return np.inf
            phi -= np.log(e.cap[i] - p)
    nv = e.flex.shape[0]
    if nv:
        xf = x.ravel()
        f += 0.5 * (xf @ (e.flex @ xf)) + e.flex_lin @ xf
    return t * f + phi


@njit(cache=True)
def centring_derivatives(x, t, e, grad, kkt):
    """Gradient (into ``grad``, flat 3 n_c) and the 3x3 Hessian blocks (into the leading
    3 n_c x 3 n_c block of ``kkt``) of :func:`centring_value`; analytic."""
    for i in range(x.shape[0]):
        qx, qy, p = x[i, 0], x[i, 1], x[i, 2]
        p13 = np.cbrt(p)
        inv13 = 1.0 / p13
        inv_p = 1.0 / p
        cx = e.c0[i] * inv13 + e.c1x[i]
        cy = e.c0[i] * inv13 + e.c1y[i]
        q2 = qx * qx + qy * qy
        g0 = t * qx * cx
        g1 = t * qy * cy
        g2 = t * (e.kappa[i] * p13 * p13 + p * e.cn[i] - e.c0[i] * q2 * inv_p * inv13 / 6.0)
        h00 = t * cx
        h11 = t * cy
        h01 = 0.0
        k = -t * e.c0[i] * inv_p * inv13 / 3.0
        h02 = k * qx
        h12 = k * qy
        h22 = t * (2.0 / 3.0 * e.kappa[i] * inv13 + e.cn[i] + 2.0 / 9.0 * e.c0[i] * q2 * inv_p * inv_p * inv13)
        if e.cone[i]:
            w = 1.0 / (e.mu2[i] * p * p - q2)
            d0, d1, d2 = -2.0 * qx, -2.0 * qy, 2.0 * e.mu2[i] * p
            g0 -= w * d0
            g1 -= w * d1
            g2 -= w * d2
            w2 = w * w
            h00 += w2 * d0 * d0 + 2.0 * w
            h11 += w2 * d1 * d1 + 2.0 * w
            h22 += w2 * d2 * d2 - 2.0 * e.mu2[i] * w
            h01 += w2 * d0 * d1
            h02 += w2 * d0 * d2
            h12 += w2 * d1 * d2
        else:
            g2 -= inv_p
            h22 += inv_p * inv_p
        if np.isfinite(e.cap[i]):
            gap = e.cap[i] - p
            g2 += 1.0 / gap
            h22 += 1.0 / (gap * gap)
        j = 3 * i
        grad[j], grad[j + 1], grad[j + 2] = g0, g1, g2
        kkt[j, j], kkt[j + 1, j + 1], kkt[j + 2, j + 2] = h00, h11, h22
        kkt[j, j + 1] = kkt[j + 1, j] = h01
        kkt[j, j + 2] = kkt[j + 2, j] = h02
        kkt[j + 1, j + 2] = kkt[j + 2, j + 1] = h12
    nv = e.flex.shape[0]
    if nv:  # the workpiece's compliance: full coupling between the contacts
        xf = x.ravel()
        g_flex = e.flex @ xf + e.flex_lin
        for a in range(nv):
            grad[a] += t * g_flex[a]
            for b in range(nv):
                if a // 3 == b // 3:
                    kkt[a, b] += t * e.flex[a, b]
                else:
                    kkt[a, b] = t * e.flex[a, b]


@njit(cache=True)
def _lu_inplace(mat, piv, n):
    """LU factors of the leading n x n of ``mat`` in place, partial pivoting (``piv``); False
    when singular."""
    for c in range(n):
        p = c
        for k in range(c + 1, n):
            if abs(mat[k, c]) > abs(mat[p, c]):
                p = k
        piv[c] = p
        if mat[p, c] == 0.0:
            return False
        if p != c:
            for l in range(n):
                mat[c, l], mat[p, l] = mat[p, l], mat[c, l]
        for k in range(c + 1, n):
            f = mat[k, c] / mat[c, c]
            mat[k, c] = f
            for l in range(c + 1, n):
                mat[k, l] -= f * mat[c, l]
    return True


@njit(cache=True)
def _lu_solve(mat, piv, n, x, off):
    """Solve with :func:`_lu_inplace`'s factors, ``x[off:off + n]`` in place."""
    for c in range(n):  # the row exchanges in their order (the factors' rows were exchanged whole)
        p = piv[c]
        if p != c:
            x[off + c], x[off + p] = x[off + p], x[off + c]
    for c in range(n):
        for k in range(c + 1, n):
            x[off + k] -= mat[k, c] * x[off + c]
    for c in range(n - 1, -1, -1):
        s = x[off + c]
        for l in range(c + 1, n):
            s -= mat[c, l] * x[off + l]
        x[off + c] = s / mat[c, c]


@njit(cache=True)
def _block_factor(kkt, a, blk, bpiv, w, schur, piv, col):
    """Factor the KKT matrix of a block-diagonal ``H`` (see :func:`newton_direction_blocks`):
    the LU factors of every 3x3 block ``H_i`` (into ``blk`` (n_c, 3, 3), pivots ``bpiv``),
    ``W = H^-1 A^T`` (into ``w``, 3 n_c x m) and the LU factors (``piv``) of the Schur
    complement ``S = A W`` (into ``schur``). ``col``: work, 3. False when singular."""
    nv = w.shape[0]
    m = a.shape[0]
    for i in range(nv // 3):
        j = 3 * i
        b = blk[i]
        for r in range(3):
            for c in range(3):
                b[r, c] = kkt[j + r, j + c]
        if not _lu_inplace(b, bpiv[i], 3):
            return False
        for k in range(m):
            col[0], col[1], col[2] = a[k, j], a[k, j + 1], a[k, j + 2]
            _lu_solve(b, bpiv[i], 3, col, 0)
            w[j, k], w[j + 1, k], w[j + 2, k] = col[0], col[1], col[2]
    for k in range(m):
        for l in range(m):
            v = 0.0
            for q in range(nv):
                v += a[k, q] * w[q, l]
            schur[k, l] = v
    return _lu_inplace(schur, piv, m)


@njit(cache=True)
def _block_solve(blk, bpiv, w, schur, piv, a, u, v, out):
    """``[[H, A^T], [A, 0]] (dx, nu) = (u, v)`` from :func:`_block_factor`'s factors, into
    ``out``: ``S nu = A H^-1 u - v``, ``dx = H^-1 u - W nu``."""
    nv = w.shape[0]
    m = w.shape[1]
    for q in range(nv):
        out[q] = u[q]
    for i in range(nv // 3):  # H^-1 u
        _lu_solve(blk[i], bpiv[i], 3, out, 3 * i)
    for k in range(m):
        s = -v[k]
        for q in range(nv):
            s += a[k, q] * out[q]
        out[nv + k] = s
    _lu_solve(schur, piv, m, out, nv)
    for q in range(nv):
        s = out[q]
        for k in range(m):
            s -= w[q, k] * out[nv + k]
        out[q] = s


@njit(cache=True)
def newton_direction_blocks(kkt, a, grad, r, sol, ws):
    """The Newton step of the KKT system ``[[H, A^T], [A, 0]] (dx, nu) = (-g, -r)`` for a
    block-diagonal ``H`` (3x3 blocks: the rigid workpiece) by block elimination (Boyd &
    Vandenberghe, Section 10.4.2): each block LU-factored with partial pivoting, the Schur
    complement ``S = A H^-1 A^T`` (m x m) LU-factored, then ``nu`` and ``dx``. Into ``sol``
    (dx, nu); ``ws``: the work arrays of :func:`block_workspace`.

    Elimination is only as accurate as the blocks are well-conditioned, which the KKT matrix
    can be when a block is not (a frictionless contact whose tangential force the equality
    rows pin, of tangential compliance 1e-16 m/N: 8e-3 of the step lost, Newton stalled), so
    one step of iterative refinement on the whole system follows (1e-4 there, and Newton
    converges in the dense solve's steps; on the examples it changes nothing measurable).
    False when a factorisation fails (the caller solves the KKT system densely)."""
    blk, bpiv, w, schur, piv, u, v, col, corr = ws
    if not _block_factor(kkt, a, blk, bpiv, w, schur, piv, col):
        return False
    nv = grad.shape[0]
    m = a.shape[0]
    for q in range(nv):
        u[q] = -grad[q]
    for k in range(m):
        v[k] = -r[k]
    _block_solve(blk, bpiv, w, schur, piv, a, u, v, sol)
    for q in range(nv):  # one step of iterative refinement: the residual -g - H dx - A^T nu,
        i3 = 3 * (q // 3)
        s = -grad[q]
        for c in range(i3, i3 + 3):
            s -= kkt[q, c] * sol[c]
        for k in range(m):
            s -= a[k, q] * sol[nv + k]
        u[q] = s
    for k in range(m):  # -r - A dx,
        s = -r[k]
        for q in range(nv):
            s -= a[k, q] * sol[q]
        v[k] = s
    _block_solve(blk, bpiv, w, schur, piv, a, u, v, corr)  # its correction
    for q in range(nv + m):
        sol[q] += corr[q]
    return True


@njit(cache=True)
def block_workspace(nv, m):
    """Work arrays of :func:`newton_direction_blocks` for ``nv = 3 n_c`` unknowns and ``m``
    equality constraints."""
    return (np.zeros((nv // 3, 3, 3)), np.zeros((nv // 3, 3), np.int64), np.zeros((nv, m)), np.zeros((m, m)),
            np.zeros(m, np.int64), np.zeros(nv), np.zeros(m), np.zeros(3), np.zeros(nv + m))


@njit(cache=True)
def _trial(x, s, dx, out):
    """out = x + s dx (``out`` may be ``x``)."""
    for i in range(x.shape[0]):
        for j in range(3):
            out[i, j] = x[i, j] + s * dx[i, j]


@njit(cache=True)
def barrier_solve(x0, a, b, e, sched):
    """Log-barrier interior-point method with (infeasible-start) Newton centring steps on
    the KKT system [[H, A^T], [A, 0]] for ``min Pi_c(x)`` subject to ``A x = b`` and the
    barrier's inequalities (Boyd & Vandenberghe Alg. 10.2 and 11.1; the step by block
    elimination, their Section 10.4.2, when ``H`` is block-diagonal, densely otherwise).

    Returns (x, newton_steps, final t, the centred point at t_final * warm_ratio, status);
    status 0 converged, 1 Newton step limit."""
    n = x0.shape[0]
    nv = 3 * n
    m = a.shape[0]
    kkt = np.zeros((nv + m, nv + m))
    kkt[:nv, nv:] = a.T
    kkt[nv:, :nv] = a
    grad = np.zeros(nv)
    rhs = np.zeros(nv + m)
    sol = np.zeros(nv + m)
    blocks = e.flex.shape[0] == 0  # rigid: H block-diagonal, the step by block elimination
    ws = block_workspace(nv, m)
    r = np.zeros(m)
    x = x0.copy()
    xt = x0.copy()
    central = x0.copy()
    have_central = False
    b_scale = max(np.max(np.abs(b)), 1.0)
    t = sched.t0
    t_final = sched.t_final
    warm_ratio = sched.warm_ratio
    steps = 0
    while True:
        final = t >= t_final
        # centring tolerance on the Newton decrement: off the central path by lam2 the energy
        # error is below (theta + lam2) / t. The decrement's round-off floor grows with the
        # size of t Pi_c (~1e-4 at t ~ 1e12), so the tolerance follows it
        tol = max(1e-3, 1e-13 * abs(centring_value(x, t, e)))
        converged = False
        for _ in range(100):
            centring_derivatives(x, t, e, grad, kkt)
            xf = x.ravel()
            r_max = 0.0
            for k in range(m):  # the equilibrium residual A x - b
                v = -b[k]
                for q in range(nv):
                    v += a[k, q] * xf[q]
                r[k] = v
                r_max = max(r_max, abs(v))
            if not (blocks and newton_direction_blocks(kkt, a, grad, r, sol, ws)):
                rhs[:nv] = -grad
                rhs[nv:] = -r
                sol[:] = np.linalg.solve(kkt, rhs)
            dx = sol[:nv].reshape(n, 3)
            steps += 1
            # Newton decrement dx^T H dx = -g.dx + nu.r (from the KKT rows)
            lam2 = 0.0
            for k in range(nv):
                lam2 -= grad[k] * sol[k]
            for k in range(m):
                lam2 += sol[nv + k] * r[k]
            feasible = r_max <= 1e-10 * b_scale
            s = 1.0
            if feasible and lam2 > 1e-4:
                f_now = centring_value(x, t, e)
                slope = 0.0
                for k in range(nv):
                    slope += grad[k] * sol[k]
                while s > 1e-12:
                    _trial(x, s, dx, xt)
                    if centring_value(xt, t, e) <= f_now + 0.25 * s * slope:
                        break
                    s *= 0.5
            else:
                while s > 1e-12:
                    _trial(x, s, dx, xt)
                    if np.isfinite(centring_value(xt, t, e)):
                        break
                    s *= 0.5
            _trial(x, s, dx, x)
            if steps > sched.max_newton:
                return x, steps, t, central, 1
            if lam2 < tol and feasible:
                converged = True
                break
        if not converged:
            return x, steps, t, central, 1
        if not have_central and t >= t_final * warm_ratio * 0.999:
            central[:, :] = x
            have_central = True
        if final:
            return x, steps, t, central, 0
        t = min(t * sched.t_factor, t_final)
        if not have_central and t > t_final * warm_ratio:
            t = t_final * warm_ratio


@njit(cache=True)
def _barrier_solve_tuples(x0, a, b, e, sched):
    return barrier_solve(x0, a, b, EnergyParams(*e), BarrierSchedule(*sched))


def call_barrier_solve(x0, a, b, e: EnergyParams, sched: BarrierSchedule):
    """:func:`barrier_solve` called from python. The bundles cross into numba as plain
    tuples and are rebuilt inside: the dispatcher types a plain tuple of arrays from its
    fingerprint cache (~1 us a call), a NamedTuple through python ``typeof`` (~10 us)."""
    return _barrier_solve_tuples(x0, a, b, tuple(e), tuple(sched))


# --------------------------------------------------------------------------- references


def centring_value_reference(x, t, e: EnergyParams) -> float:
    """Numpy reference of :func:`centring_value` (vectorised over contacts)."""
    x = np.asarray(x, float)
    qx, qy, p = x[:, 0], x[:, 1], x[:, 2]
    if np.any(p <= 0.0):
        return np.inf
    p13 = np.cbrt(p)
    f = np.sum(0.6 * e.kappa * p * p13 * p13 + 0.5 * e.cn * p * p
               + 0.5 * (qx * qx * (e.c0 / p13 + e.c1x) + qy * qy * (e.c0 / p13 + e.c1y)))
    sv = e.mu2 * p * p - qx * qx - qy * qy
    if np.any(sv[e.cone] <= 0.0):
        return np.inf
    capped = np.isfinite(e.cap)
    if np.any(p[capped] >= e.cap[capped]):
        return np.inf
    phi = -np.sum(np.log(sv[e.cone])) - np.sum(np.log(p[~e.cone])) - np.sum(np.log(e.cap[capped] - p[capped]))
    return float(t * (f + _flex_energy(x, e)) + phi)


def _flex_energy(x, e: EnergyParams) -> float:
    """The flexible workpiece's complementary energy ``x^T C x / 2 + c^T x`` (0 when rigid)."""
    if not e.flex.shape[0]:
        return 0.0
    xf = np.asarray(x, float).ravel()
    return float(0.5 * xf @ e.flex @ xf + e.flex_lin @ xf)


def centring_derivatives_reference(x, t, e: EnergyParams):
    """Numpy reference of :func:`centring_derivatives`: (gradient (3 n_c,), Hessian
    (3 n_c, 3 n_c)), block-diagonal (full with a flexible workpiece's compliance), written as the
    sum of the energy's and the barrier's."""
    x = np.asarray(x, float)
    n = x.shape[0]
    qx, qy, p = x[:, 0], x[:, 1], x[:, 2]
    p13 = np.cbrt(p)
    cx = e.c0 / p13 + e.c1x
    cy = e.c0 / p13 + e.c1y
    q2 = qx * qx + qy * qy
    g = np.zeros((n, 3))
    h = np.zeros((n, 3, 3))
    # energy: d/dQ = Q c, d/dP = kappa P^(2/3) + c_n P - c0 |Q|^2 P^(-4/3) / 6
    g[:, 0] = t * qx * cx
    g[:, 1] = t * qy * cy
    g[:, 2] = t * (e.kappa * p13 * p13 + p * e.cn - e.c0 * q2 / (p * p13) / 6.0)
    h[:, 0, 0] = t * cx
    h[:, 1, 1] = t * cy
    h[:, 0, 2] = h[:, 2, 0] = -t * e.c0 / (p * p13) / 3.0 * qx
    h[:, 1, 2] = h[:, 2, 1] = -t * e.c0 / (p * p13) / 3.0 * qy
    h[:, 2, 2] = t * (2.0 / 3.0 * e.kappa / p13 + e.cn + 2.0 / 9.0 * e.c0 * q2 / (p * p * p13))
    # cone barrier -log(s), s = mu^2 P^2 - |Q|^2: grad -ds/s, Hessian ds ds^T / s^2 - d2s / s
    cone = e.cone
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(cone, 1.0 / (e.mu2 * p * p - q2), 0.0)
    ds = np.stack([-2.0 * qx, -2.0 * qy, 2.0 * e.mu2 * p], axis=1)
    d2s = np.zeros((n, 3, 3))
    d2s[:, 0, 0] = d2s[:, 1, 1] = -2.0
    d2s[:, 2, 2] = 2.0 * e.mu2
    g -= w[:, None] * ds
    h += (w * w)[:, None, None] * ds[:, :, None] * ds[:, None, :] - w[:, None, None] * d2s
    # -log P without a cone, -log(P_y - P) where capped
    g[:, 2] -= np.where(cone, 0.0, 1.0 / p)
    h[:, 2, 2] += np.where(cone, 0.0, 1.0 / (p * p))
    capped = np.isfinite(e.cap)
    gap = np.where(capped, e.cap - p, 1.0)
    g[:, 2] += np.where(capped, 1.0 / gap, 0.0)
    h[:, 2, 2] += np.where(capped, 1.0 / (gap * gap), 0.0)
    hess = np.zeros((3 * n, 3 * n))
    for i in range(n):
        hess[3 * i:3 * i + 3, 3 * i:3 * i + 3] = h[i]
    g = g.ravel()
    if e.flex.shape[0]:  # the workpiece's compliance (full)
        g = g + t * (e.flex @ x.ravel() + e.flex_lin)
        hess = hess + t * e.flex
    return g, hess


def energy_reference(x, e: EnergyParams) -> float:
    """Pi_c(x), eq. (16): the objective :func:`barrier_solve` minimises (t -> inf)."""
    x = np.asarray(x, float).reshape(-1, 3)
    qx, qy, p = x[:, 0], x[:, 1], x[:, 2]
    p13 = np.cbrt(np.maximum(p, 1e-300))
    return float(np.sum(0.6 * e.kappa * p * p13 * p13 + 0.5 * e.cn * p * p
                        + 0.5 * (qx * qx * (e.c0 / p13 + e.c1x) + qy * qy * (e.c0 / p13 + e.c1y))) + _flex_energy(x, e))
