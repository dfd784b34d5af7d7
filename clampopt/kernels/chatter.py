"""Matrix exponential and the monodromy matrices of the regenerative delay equation over one
tooth period (the model is described in :mod:`clampopt.checks.chatter`).

Zeroth-order semi-discretisation (Insperger & Stépán 2004): on interval ``i`` of the tooth
period (``m`` intervals of ``dt``) the state ``y = (q, q')`` follows
``y_(i+1) = P_i y_i + R_i (s_(i-m) + s_(i-m+1)) / 2`` with ``P_i`` and ``R_i`` from one
exponential of the augmented matrix ``[[A_i, B_i], [0, 0]] dt``; the map of
``z_i = (y_i, s_(i-1), ..., s_(i-m))`` over the period is the monodromy matrix.

Full discretisation (eq. (9) of :mod:`clampopt.checks.chatter`): the exponential weights are
depth-independent (:class:`FDMap`), each interval a Woodbury-solved implicit step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg
from numba import njit

#: Coefficients of the [13/13] Padé approximant of exp (Higham 2005)
PADE13 = np.array([64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
                   129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
                   40840800.0, 960960.0, 16380.0, 182.0, 1.0])
#: 1-norm up to which the [13/13] approximant needs no scaling (Higham 2005, theta_13)
THETA13 = 5.371920351148152


class SDMap(NamedTuple):
    """Depth-independent parts of the semi-discretised map at one spindle speed."""

    a0: np.ndarray  # (2n, 2n) constant system matrix
    s_i: np.ndarray  # (m, n, n) interval averages of the lower blocks of A(t) - a0, per unit depth
    g_i: np.ndarray  # (m, n, r) interval averages of -B_d(t), per unit depth
    engaged: np.ndarray  # (m,) bool: some tooth cuts in the interval
    e_free: np.ndarray  # (2n, 2n) exp(a0 dt)
    c_hat: np.ndarray  # (r, 2n) delayed part of the state, s = c_hat y
    dt: float  # interval length, s


@njit(cache=True)
def expm(a):
    """Matrix exponential, scaling and squaring with the [13/13] Padé approximant (Higham
    2005) for small dense matrices."""
    b = PADE13
    n = a.shape[0]
    norm = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(a[i, j])
        norm = max(norm, s)
    sq = 0
    if norm > THETA13:
        sq = int(np.ceil(np.log2(norm / THETA13)))
    x = a / (2.0 ** sq)
    ident = np.eye(n)
    x2 = x @ x
    x4 = x2 @ x2
    x6 = x4 @ x2
    u = x @ (x6 @ (b[13] * x6 + b[11] * x4 + b[9] * x2) + b[7] * x6 + b[5] * x4 + b[3] * x2 + b[1] * ident)
    v = x6 @ (b[12] * x6 + b[10] * x4 + b[8] * x2) + b[6] * x6 + b[4] * x4 + b[2] * x2 + b[0] * ident
    r = np.ascontiguousarray(np.linalg.solve(v - u, v + u))
    for _ in range(sq):
        r = r @ r
    return r


@njit(cache=True)
def monodromy(depth, sd):
    """Monodromy matrix of the zeroth-order SD map at axial depth ``depth``, dimension
    ``2n + m r``."""
    a0, s_i, g_i, engaged, e_free, c_hat, dt = sd.a0, sd.s_i, sd.g_i, sd.engaged, sd.e_free, sd.c_hat, sd.dt
    m = s_i.shape[0]
    n = s_i.shape[1]
    r = g_i.shape[2]
    ns = 2 * n
    d = ns + m * r
    y = np.zeros((m + 1, ns, d))
    for i in range(ns):
        y[0, i, i] = 1.0
    aug = np.zeros((ns + r, ns + r))
    for i in range(m):
        if engaged[i]:
            aug[:, :] = 0.0
            aug[:ns, :ns] = a0
            aug[n:ns, :n] += depth * s_i[i]
            aug[n:ns, ns:] = -depth * g_i[i]
            e = expm(aug * dt)
            y[i + 1] = np.ascontiguousarray(e[:ns, :ns]) @ y[i]
            q = 0.5 * np.ascontiguousarray(e[:ns, ns:])  # half of R_i
            # delayed samples s_(i-m) (slot m-i) and s_(i-m+1) (slot m-i-1; slot 0 = c_hat y_0)
            j = m - i
            y[i + 1, :, ns + (j - 1) * r:ns + j * r] += q
            if j - 1 >= 1:
                y[i + 1, :, ns + (j - 2) * r:ns + (j - 1) * r] += q
            else:
                y[i + 1, :, :ns] += q @ c_hat
        else:
            y[i + 1] = e_free @ y[i]
    phi = np.zeros((d, d))
    phi[:ns] = y[m]
    for k in range(1, m + 1):  # slot k of z_m holds s_(m-k)
        phi[ns + (k - 1) * r:ns + k * r] = c_hat @ y[m - k]
    return phi


# --------------------------------------------------------------------------- references


def expm_reference(a) -> np.ndarray:
    """Numpy reference of :func:`expm` (the same scaling and squaring Padé formula)."""
    a = np.asarray(a, float)
    b = PADE13
    norm = np.abs(a).sum(axis=0).max(initial=0.0)
    sq = int(np.ceil(np.log2(norm / THETA13))) if norm > THETA13 else 0
    x = a / 2.0**sq
    ident = np.eye(a.shape[0])
    x2 = x @ x
    x4 = x2 @ x2
    x6 = x4 @ x2
    u = x @ (x6 @ (b[13] * x6 + b[11] * x4 + b[9] * x2) + b[7] * x6 + b[5] * x4 + b[3] * x2 + b[1] * ident)
    v = x6 @ (b[12] * x6 + b[10] * x4 + b[8] * x2) + b[6] * x6 + b[4] * x4 + b[2] * x2 + b[0] * ident
    r = np.linalg.solve(v - u, v + u)
    for _ in range(sq):
        r = r @ r
    return r


def monodromy_reference(depth, sd: SDMap) -> np.ndarray:
    """The monodromy matrix as the product of the per-interval maps of
    ``z_i = (y_i, s_(i-1), ..., s_(i-m))`` (one (d, d) matrix an interval, numpy and
    :func:`scipy.linalg.expm`)."""
    m, n = sd.s_i.shape[:2]
    r = sd.g_i.shape[2]
    ns = 2 * n
    d = ns + m * r
    phi = np.eye(d)
    for i in range(m):
        a = sd.a0.copy()
        a[n:, :n] += depth * sd.s_i[i]
        bd = np.zeros((ns, r))
        bd[n:] = -depth * sd.g_i[i]
        if not sd.engaged[i]:
            a, bd = sd.a0, np.zeros((ns, r))
        aug = np.zeros((ns + r, ns + r))
        aug[:ns, :ns] = a
        aug[:ns, ns:] = bd
        e = scipy.linalg.expm(aug * sd.dt)
        step = np.zeros((d, d))
        step[:ns, :ns] = e[:ns, :ns]
        # y_(i+1) += R_i (s_(i-m) + s_(i-m+1)) / 2: the last slot and the one before it
        step[:ns, ns + (m - 1) * r:] += 0.5 * e[:ns, ns:]
        if m >= 2:
            step[:ns, ns + (m - 2) * r:ns + (m - 1) * r] += 0.5 * e[:ns, ns:]
        else:
            step[:ns, :ns] += 0.5 * e[:ns, ns:] @ sd.c_hat
        # shift: the new s_i = c_hat y_i in slot 1, the others one slot down
        step[ns:ns + r, :ns] = sd.c_hat
        step[ns + r:, ns:ns + (m - 1) * r] = np.eye((m - 1) * r)
        phi = step @ phi
    return phi


# --------------------------------------------------------------------------- full discretisation


class FDMap(NamedTuple):
    """Depth-independent parts of the full-discretisation map at one spindle speed (the
    model is in :mod:`clampopt.checks.chatter`, eqs. (6)-(9)). All weights are per unit axial
    depth; ``q = 2 r`` (the chip ``r`` and its rate ``r'`` at an interval's end)."""

    e0: np.ndarray  # (2n, 2n) exp(A0 dt)
    u_now: np.ndarray  # (m, 2n, q) weights of (r_i, dt r'_i) = v y_i
    u_next: np.ndarray  # (m, 2n, q) weights of (r_(i+1), dt r'_(i+1)) = v y_(i+1)
    u_del: np.ndarray  # (m, p, 2n, r) weights of the delayed samples s_(i-m+nodes[j])
    nodes: np.ndarray  # (p,) int64, ascending: offsets of the delayed nodes from i - m
    v: np.ndarray  # (q, 2n): (s, dt s') of the state, s = c_hat y
    c_hat: np.ndarray  # (r, 2n)
    engaged: np.ndarray  # (m,) bool: some tooth cuts in the interval


@njit(cache=True)
def _mul(out, coef, src, c0, c1, accumulate):
    """``out[:, c0:c1] (+)= coef @ src[:, c0:c1]``, skipping the zeros of ``coef`` (``exp(A0 dt)``
    of a modal system has four non-zeros a degree of freedom), the column loop innermost."""
    for i in range(coef.shape[0]):
        if not accumulate:
            for c in range(c0, c1):
                out[i, c] = 0.0
        for j in range(coef.shape[1]):
            cij = coef[i, j]
            if cij != 0.0:
                for c in range(c0, c1):
                    out[i, c] += cij * src[j, c]


@njit(cache=True)
def _inverse(a):
    """Inverse of a small matrix by Gauss-Jordan elimination with partial pivoting."""
    n = a.shape[0]
    w = a.copy()
    inv = np.eye(n)
    for col in range(n):
        piv = col
        for i in range(col + 1, n):
            if abs(w[i, col]) > abs(w[piv, col]):
                piv = i
        if piv != col:
            for c in range(n):
                w[col, c], w[piv, c] = w[piv, c], w[col, c]
                inv[col, c], inv[piv, c] = inv[piv, c], inv[col, c]
        f = 1.0 / w[col, col]
        for c in range(n):
            w[col, c] *= f
            inv[col, c] *= f
        for i in range(n):
            if i != col and w[i, col] != 0.0:
                g = w[i, col]
                for c in range(n):
                    w[i, c] -= g * w[col, c]
                    inv[i, c] -= g * inv[col, c]
    return inv


@njit(cache=True)
def fd_monodromy(depth, fd):
    """Monodromy matrix of the full-discretisation map at axial depth ``depth``: the state
    ``z_i = (y_i, s_(i-1), ..., s_(i-L))`` with ``L = m - nodes[0]`` delayed samples, over one
    tooth period; dimension ``2n + L r``. Per interval (eq. (9)),
    ``(I - a U_next v) y_(i+1) = e0 y_i + a U_now v y_i - a sum_j U_del,j s_(i-m+nodes[j])``,
    solved by the Woodbury identity (``U_next v`` has rank ``q``). Only the columns of
    ``y_i`` that are not yet zero are carried: those of ``y_0`` and of the delayed samples
    the intervals so far have read, which with the slots stored oldest first (internally)
    are one leading block of columns."""
    e0, u_now, u_next, u_del, nodes, v, c_hat, engaged = fd
    m = u_now.shape[0]
    ns = e0.shape[0]
    q = v.shape[0]
    r = c_hat.shape[0]
    p = nodes.shape[0]
    lag = m - nodes[0]
    d = ns + lag * r
    s = np.zeros((m + 1, r, d))  # s_j = c_hat y_j of this period (internal column order)
    y = np.zeros((ns, d))
    b = np.zeros((ns, d))
    vy = np.zeros((q, d))
    corr = np.zeros((q, d))
    for i in range(ns):
        y[i, i] = 1.0
    _mul(s[0], c_hat, y, 0, ns, False)
    un = np.zeros((ns, q))
    uw = np.zeros((ns, q))
    w = np.zeros((ns, r))
    lhs = np.zeros((q, q))
    hi = ns  # columns 0..hi-1 are in use; slot l of z_0 is internal column ns + (lag - l) r
    for k in range(m):
        top = m - k - nodes[p - 1]  # the newest slot of z_0 this interval reads
        if top >= 1:
            hi = max(hi, ns + (lag - top + 1) * r)
        _mul(b, e0, y, 0, hi, False)
        if engaged[k]:
            for i in range(ns):
                for t in range(q):
                    un[i, t] = depth * u_next[k, i, t]
                    uw[i, t] = depth * u_now[k, i, t]
            _mul(lhs, v, un, 0, q, False)  # I - v a U_next
            for t in range(q):
                for t2 in range(q):
                    lhs[t, t2] = -lhs[t, t2]
                lhs[t, t] += 1.0
            small = _inverse(lhs)
            _mul(vy, v, y, 0, hi, False)
            _mul(b, uw, vy, 0, hi, True)
            for jn in range(p):
                j = k - m + nodes[jn]
                for i in range(ns):
                    for t in range(r):
                        w[i, t] = -depth * u_del[k, jn, i, t]
                if j < 0:  # a sample of the previous period: slot -j of z_0
                    col = ns + (lag + j) * r
                    for i in range(ns):
                        for t in range(r):
                            b[i, col + t] += w[i, t]
                else:
                    _mul(b, w, s[j], 0, hi, True)
            _mul(vy, v, b, 0, hi, False)
            _mul(corr, small, vy, 0, hi, False)
            _mul(b, un, corr, 0, hi, True)
        y, b = b, y
        _mul(s[k + 1], c_hat, y, 0, hi, False)
    phi = np.zeros((d, d))
    for slot in range(lag + 1):  # the columns in the documented order: y_0, then slot 1, 2, ...
        c_int = 0 if slot == 0 else ns + (lag - slot) * r
        c_ext = 0 if slot == 0 else ns + (slot - 1) * r
        width = ns if slot == 0 else r
        for c in range(width):
            for i in range(ns):
                phi[i, c_ext + c] = y[i, c_int + c]
            for row in range(1, lag + 1):  # slot ``row`` of z_m holds s_(m - row)
                j = m - row
                if j >= 0:
                    for t in range(r):
                        phi[ns + (row - 1) * r + t, c_ext + c] = s[j, t, c_int + c]
    for row in range(1, lag + 1):  # older than this period: slot -j of z_0
        j = m - row
        if j < 0:
            for t in range(r):
                phi[ns + (row - 1) * r + t, ns + (-j - 1) * r + t] = 1.0
    return phi


def fd_monodromy_reference(depth, fd: FDMap) -> np.ndarray:
    """The full-discretisation monodromy matrix as the product of the per-interval maps
    ``z_(i+1) = T_i z_i`` (one (d, d) matrix an interval, the implicit step by a dense
    solve instead of the Woodbury identity)."""
    m, ns = fd.u_now.shape[:2]
    r = fd.c_hat.shape[0]
    lag = m - int(fd.nodes[0])
    d = ns + lag * r
    phi = np.eye(d)
    for k in range(m):
        step = np.zeros((d, d))
        if fd.engaged[k]:
            lhs = np.eye(ns) - depth * fd.u_next[k] @ fd.v
            rhs = np.zeros((ns, d))
            rhs[:, :ns] = fd.e0 + depth * fd.u_now[k] @ fd.v
            for jn, node in enumerate(fd.nodes):  # s_(k-m+node) sits in slot m - node of z_k
                slot = m - int(node)
                rhs[:, ns + (slot - 1) * r:ns + slot * r] -= depth * fd.u_del[k, jn]
            step[:ns] = np.linalg.solve(lhs, rhs)
        else:
            step[:ns, :ns] = fd.e0
        step[ns:ns + r, :ns] = fd.c_hat  # the new slot 1: s_k = c_hat y_k
        step[ns + r:, ns:ns + (lag - 1) * r] = np.eye((lag - 1) * r)  # the others one slot down
        phi = step @ phi
    return phi
