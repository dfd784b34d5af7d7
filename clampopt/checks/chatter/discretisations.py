"""The discretisations of the regenerative DDE, one registered class each
(:data:`clampopt.registry.CHATTER_METHODS`): the full discretisation, eqs. (6)-(9), and the
zeroth-order semi-discretisation, eqs. (4)-(5), of :mod:`clampopt.checks.chatter`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.checks.chatter.system import _coupling, _Structure
from clampopt.kernels.chatter import FDMap, SDMap, fd_monodromy, monodromy
from clampopt.registry import CHATTER_METHODS


def _lagrange_basis(nodes):
    """Coefficients (ascending powers of ``s``) of the Lagrange polynomials on ``nodes``."""
    out = []
    for j, xj in enumerate(nodes):
        c = np.array([1.0])
        for i, xi in enumerate(nodes):
            if i != j:
                c = np.convolve(c, [-xi, 1.0]) / (xj - xi)
        out.append(c)
    return out


#: cubic Hermite basis on [0, 1] (ascending powers): value and slope at 0, value and slope at 1
_HERMITE = ([1.0, 0.0, -3.0, 2.0], [0.0, 1.0, -2.0, 1.0], [0.0, 0.0, 3.0, -2.0], [0.0, 0.0, -1.0, 1.0])
_LINEAR = ([1.0, -1.0], [0.0, 1.0])


@dataclass(frozen=True)
class FullDiscretisation:
    """Full discretisation of the regenerative DDE (Ding, Zhu, Zhang & Ding 2010): the
    structure's own motion exact (``exp(A0 dt)`` and its moments, the same at every depth), the
    cutting term ``a G_i (s(t) - s(t - T))`` interpolated over each interval, eqs. (6)-(9):
    the present chip by ``present`` ('hermite': cubic from ``s`` and ``s'`` at both ends;
    'linear': Ding's first order) and the delayed one by the Lagrange polynomial through the
    samples ``s_(i-m+j)``, ``j`` in ``nodes``."""

    present: str
    nodes: tuple
    label: str  # what the CLI calls it

    @property
    def min_intervals(self) -> int:
        return max(2, max(self.nodes) + 1)

    def speed_map(self, st: _Structure, h, dt: float, engaged) -> FDMap:
        """The depth-independent weights of eq. (9) at one speed."""
        hermite = self.present == "hermite"
        polys = [*(_HERMITE if hermite else _LINEAR), *_lagrange_basis(self.nodes)]
        e0, w = st.exp_weights(dt, polys)  # w: (P, 2n, n)
        g = _coupling(st, h)  # (m, n, r)
        m, n, r = g.shape
        p_count, ns = w.shape[:2]
        wg = (w.reshape(p_count * ns, n) @ g.transpose(1, 0, 2).reshape(n, m * r))  # W_p G_i for every p, i
        wg = wg.reshape(p_count, ns, m, r).transpose(0, 2, 1, 3)  # (P, m, 2n, r)
        if hermite:  # s(u) = h00 s_i + h10 dt s'_i + h01 s_(i+1) + h11 dt s'_(i+1)
            u_now, u_next, u_del = np.concatenate(wg[:2], axis=2), np.concatenate(wg[2:4], axis=2), wg[4:]
        else:  # s(u) = (1 - u/dt) s_i + (u/dt) s_(i+1)
            zero = np.zeros_like(wg[0])
            u_now, u_next, u_del = np.concatenate([wg[0], zero], axis=2), np.concatenate([wg[1], zero], axis=2), wg[2:]
        v = np.vstack([st.c_hat, dt * st.c_rate])  # v y = (s, dt s')
        return FDMap(e0, np.ascontiguousarray(u_now), np.ascontiguousarray(u_next),
                     np.ascontiguousarray(u_del.transpose(1, 0, 2, 3)), np.asarray(self.nodes, np.int64),
                     np.ascontiguousarray(v), np.ascontiguousarray(st.c_hat), np.asarray(engaged, bool))

    def monodromy(self, depth_m: float, speed_map: FDMap) -> np.ndarray:
        return fd_monodromy(float(depth_m), speed_map)


@dataclass(frozen=True)
class ZerothOrderSemiDiscretisation:
    """Zeroth-order semi-discretisation (Insperger & Stépán 2004), eqs. (4)-(5): ``A(t)`` and
    ``B(t)`` averaged over each interval, the delayed state the mean of its two samples, each
    interval solved exactly (one exponential per interval and depth)."""

    min_intervals = 2
    label = "zeroth-order semi-discretisation"

    def speed_map(self, st: _Structure, h, dt: float, engaged) -> SDMap:
        g = _coupling(st, h)
        s_i = np.ascontiguousarray(np.einsum("ij,mjk,lk->mil", st.mb, h, st.b) / st.w_ref_rad_s)
        return SDMap(st.a0, s_i, g, np.asarray(engaged, bool), scipy.linalg.expm(st.a0 * dt), st.c_hat, float(dt))

    def monodromy(self, depth_m: float, speed_map: SDMap) -> np.ndarray:
        return monodromy(float(depth_m), speed_map)


DEFAULT_METHOD = "fdm"

CHATTER_METHODS.register(
    "fdm", "full discretisation, cubic Hermite present chip and quintic Lagrange delayed chip (default)",
    aliases=("full-discretisation",))(FullDiscretisation("hermite", (-2, -1, 0, 1, 2, 3), "full discretisation"))
CHATTER_METHODS.register(
    "fdm1", "first-order full discretisation (Ding et al. 2010): both chips linear")(
    FullDiscretisation("linear", (0, 1), "first-order full discretisation"))
CHATTER_METHODS.register(
    "sd0", "zeroth-order semi-discretisation (Insperger & Stépán 2004), the cross-check",
    aliases=("semi-discretisation",))(ZerothOrderSemiDiscretisation())



def chatter_method(name: str | None = None):
    """The registered discretisation ``name`` (an alias is fine; ``None``: the default)."""
    return CHATTER_METHODS.get(name or DEFAULT_METHOD)
