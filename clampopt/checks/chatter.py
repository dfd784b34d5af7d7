"""Regenerative chatter stability of milling: full discretisation, semi-discretisation, lobes.

Model (SI units throughout). Pass plane ``(x, y)``: ``x`` the feed direction, ``y`` normal to
it, tooth angle ``phi_j(t) = Omega t + 2 pi (j-1)/N`` measured clockwise from ``+y``, tooth
``j`` engaged when ``phi_st <= phi_j mod 2 pi <= phi_ex`` (the conventions of
:mod:`clampopt.cutting`). With the regenerative relative displacement
``d = r(t) - r(t - T)`` of the tool minus the workpiece at the cutting point, the dynamic chip
is ``h_j = d_x sin(phi_j) + d_y cos(phi_j)``, ``F_t = K_t a h``, ``F_n = K_n a h`` and the
force on the TOOL is ``F_x = sum(-F_t cos phi - F_n sin phi)``,
``F_y = sum(F_t sin phi - F_n cos phi)``, i.e.

    F(t) = a_p H(t) [r(t) - r(t - T)],                                             (1)

    H = sum_j g_j [[-K_t s c - K_n s^2,  -K_t c^2 - K_n s c],
                   [ K_t s^2 - K_n s c,   K_t s c - K_n c^2]],  s, c = sin, cos phi_j.   (2)

(For a tool flexible in ``x`` only, ``m x'' + c x' + k x = -a_p h(t) [x(t) - x(t - T)]`` with
``h(t) = -H_xx = sum g_j sin phi_j (K_t cos phi_j + K_n sin phi_j)``, Insperger & Stépán's
benchmark.)

Structure (:class:`ModalSystem`): ``M q'' + C q' + K q = B F`` and ``r = B^T q`` (3), with
``F`` the force on the tool. A tool mode enters with ``+`` its displacement at the cutting
point, a workpiece mode (which receives ``-F``) with ``-`` its displacement, so ``B`` stays
collocated (``r = B^T q``) in both cases.

Semi-discretisation (Insperger & Stépán, Int. J. Numer. Meth. Engng 61 (2004) 117-141,
zeroth order): with ``y = (q, q')`` the DDE (1)-(3) reads ``y' = A(t) y + B_d(t) y(t - T)``.
The tooth period ``T = 60 / (N n)`` is cut into ``m`` intervals ``dt = T/m``; on interval
``i`` the periodic coefficients are replaced by their interval averages ``A_i``, ``B_i``
(``H`` averaged in closed form) and the delayed state by the average of the two samples
around ``t_i + dt/2 - T``:

    y' = A_i y(t) + B_i (y_(i-m) + y_(i-m+1)) / 2,                                   (4)

solved exactly: ``y_(i+1) = P_i y_i + R_i (y_(i-m) + y_(i-m+1)) / 2`` with
``P_i = exp(A_i dt)``, ``R_i = int_0^dt exp(A_i u) du B_i`` (both from one exponential of
the augmented matrix ``[[A_i, B_i], [0, 0]] dt``) (5). The discrete map of
``z_i = (y_i, s_(i-1), ..., s_(i-m))`` over one period is the monodromy matrix ``Phi``; the
cut is asymptotically stable iff its spectral radius is below 1. Only the part ``s`` of the
delayed state that the force sees (``s = U^T B^T q``, ``U`` a basis of the range of
``B^T``) is kept in ``z``: dimension ``2 n + m rank(B)``.

Full discretisation (Ding, Zhu, Zhang & Ding, Int. J. Mach. Tools Manuf. 50 (2010) 502-509;
the default, method 'fdm'). Written as ``y' = A0 y + a G(t) (s(t) - s(t - T))`` with the
constant structure ``A0`` and ``G = [0; M^-1 B H U]`` (``H`` again averaged over each
interval, ``G_i``), the variation of constants over interval ``i`` is exact,

    y_(i+1) = e^(A0 dt) y_i + a int_0^dt e^(A0 (dt - u)) G_i (s(t_i + u) - s(t_i + u - T)) du,   (6)

and only the chip is interpolated: the present one by the cubic Hermite polynomial through
``s_i, s'_i, s_(i+1), s'_(i+1)`` (``s' = c_rate y`` is part of the state), the delayed one by
the Lagrange polynomial through the six samples ``s_(i-m-2) .. s_(i-m+3)`` (quintic; the
last ones, ``i - m + 3 <= i``, already of this period). With ``u = dt sigma`` every basis
polynomial ``p(sigma)`` gives one weight

    W_p = int_0^dt e^(A0 (dt - u)) p(u / dt) du = dt sum_k c_k k! phi_(k+1)(A0 dt),          (7)

    phi_j(X) = int_0^1 e^(X (1 - sigma)) sigma^(j-1) / (j-1)! d sigma,                       (8)

computed once per speed (from the eigen-decomposition of ``A0``); the depth enters only as
the factor ``a``. The step is implicit in ``y_(i+1)`` through the present chip, a rank-2r
correction solved by the Woodbury identity:

    (I - a U_next,i v) y_(i+1) = e^(A0 dt) y_i + a U_now,i v y_i
                                 - a sum_j W_(l_j) G_i s_(i-m+j),   v y = (s, dt s'),         (9)

``U_now,i = [W_h00 G_i, W_h10 G_i]``, ``U_next,i = [W_h01 G_i, W_h11 G_i]``. The interpolation
errors are O(dt^4) (present chip) and O(dt^6) (delayed chip) in an interval: the error that
dominates the zeroth- and first-order methods where a vibration spans few intervals (the
delayed chip taken constant or linear) is gone, and what remains converges at second order
(the interval averages of ``H``; the chip's kinks at tooth entry and exit) with a small
constant (measured on the benchmark: 0.24 % from
40 to 80 intervals at 5000 rpm against 11.5 % for the zeroth order, ratio ~4 per halving at
15000 rpm). 'fdm1' is Ding's first-order scheme (both chips linear). Dimension of the
monodromy matrix ``2 n + (m + 2) r``.

Small-gain bound (the walk's cold start): with ``B = B U U^T`` the regenerative loop is
``s = U^T G U * a (U^T H U) (s - s(. - T))``, whose L2 gain is at most
``a sup_t ||U^T H(t) U|| 2 ||U^T G U||_inf``; the cut is stable at every speed for

    a < 1 / (2 sup_t ||U^T H U|| ||U^T G U||_inf).                                          (10)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.kernels.chatter import FDMap, SDMap, fd_monodromy, monodromy
from clampopt.registry import CHATTER_METHODS

__all__ = [
    "MillingCut",
    "ModalSystem",
    "directional_coefficients",
    "directional_average",
    "CHATTER_METHODS",
    "DEFAULT_METHOD",
    "FullDiscretisation",
    "ZerothOrderSemiDiscretisation",
    "chatter_method",
    "monodromy_spectral_radius",
    "small_gain_depth",
    "critical_depth",
    "stability_lobes",
    "zero_order_min_depth",
    "ChatterResult",
    "cutting_point_system",
    "milling_cut",
    "pass_chatter",
    "pass_lobes",
    "resolved_min_speed_rpm",
]

TWO_PI = 2.0 * np.pi


# ---------------------------------------------------------------------------------------
# Cutting: engagement and directional coefficients
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MillingCut:
    """Linear cutting-force model of one pass: coefficients (Pa), teeth and engagement (rad)."""

    k_t_pa: float
    k_n_pa: float
    n_teeth: int
    phi_st_rad: float
    phi_ex_rad: float
    more_arcs_rad: tuple = ()  # further (start, exit) arcs of a multi-arc immersion (G-code paths)

    @property
    def arcs_rad(self) -> tuple:
        return ((self.phi_st_rad, self.phi_ex_rad),) + tuple(self.more_arcs_rad)

    @classmethod
    def from_immersion(cls, k_t_pa: float, k_n_pa: float, n_teeth: int, radial_ratio: float,
                       down_milling: bool = True) -> "MillingCut":
        """Engagement from ``a_e / D``: down milling ``phi_st = arccos(2 a_e/D - 1)``,
        ``phi_ex = pi``; up milling ``phi_st = 0``, ``phi_ex = arccos(1 - 2 a_e/D)``."""
        ratio = min(max(float(radial_ratio), 0.0), 1.0)
        if down_milling:
            st, ex = float(np.arccos(2 * ratio - 1)), float(np.pi)
        else:
            st, ex = 0.0, float(np.arccos(1 - 2 * ratio))
        return cls(float(k_t_pa), float(k_n_pa), int(n_teeth), st, ex)

    def tooth_period_s(self, spindle_speed_rpm: float) -> float:
        """T = 60 / (N n)."""
        return 60.0 / (self.n_teeth * spindle_speed_rpm)


def directional_coefficients(tooth_angles_rad, k_t_pa, k_n_pa, phi_st_rad, phi_ex_rad, n_teeth):
    """Instantaneous directional matrix ``H`` (N/m per m of axial depth, i.e. Pa), eq. (2).

    ``tooth_angles_rad``: angle(s) ``phi_1 = Omega t`` of tooth 1, any shape; the other teeth
    follow at the pitch ``2 pi / N``. Returns shape ``(..., 2, 2)``; ``F = a_p H d`` is the
    force on the tool for the regenerative relative displacement ``d`` (tool minus
    workpiece)."""
    phi1 = np.asarray(tooth_angles_rad, float)
    phi = phi1[..., None] + TWO_PI * np.arange(n_teeth) / n_teeth
    ang = np.mod(phi, TWO_PI)
    g = ((ang >= phi_st_rad) & (ang <= phi_ex_rad)).astype(float)
    s, c = np.sin(phi), np.cos(phi)
    h = np.empty(phi1.shape + (2, 2))
    h[..., 0, 0] = np.sum(g * (-k_t_pa * s * c - k_n_pa * s * s), axis=-1)
    h[..., 0, 1] = np.sum(g * (-k_t_pa * c * c - k_n_pa * s * c), axis=-1)
    h[..., 1, 0] = np.sum(g * (k_t_pa * s * s - k_n_pa * s * c), axis=-1)
    h[..., 1, 1] = np.sum(g * (k_t_pa * s * c - k_n_pa * c * c), axis=-1)
    return h


def _primitives(phi):
    """Antiderivatives of (sin cos, sin^2, cos^2)."""
    return -np.cos(2 * phi) / 4, phi / 2 - np.sin(2 * phi) / 4, phi / 2 + np.sin(2 * phi) / 4


def directional_average(phi1_start_rad, dphi_rad: float, cut: MillingCut):
    """Exact average of ``H`` (eq. (2)) over tooth-1 angles ``[phi, phi + dphi]``, for every
    start angle given; shape ``(..., 2, 2)``. The engaged part of each tooth's sweep is
    integrated in closed form, so entry and exit inside an interval are exact."""
    if dphi_rad <= 0:
        raise ValueError("dphi_rad must be positive")
    p0 = np.asarray(phi1_start_rad, float)
    lo = np.mod(p0[..., None] + TWO_PI * np.arange(cut.n_teeth) / cut.n_teeth, TWO_PI)  # (..., N)
    hi = lo + dphi_rad
    isc = np.zeros(lo.shape)
    iss = np.zeros(lo.shape)
    icc = np.zeros(lo.shape)
    n_wrap = int(np.ceil((TWO_PI + dphi_rad) / TWO_PI)) + 1
    for k in range(-1, n_wrap):
        for st, ex in cut.arcs_rad:
            a = np.maximum(lo, st + TWO_PI * k)
            b = np.minimum(hi, ex + TWO_PI * k)
            b = np.maximum(a, b)
            fa, fb = _primitives(a), _primitives(b)
            isc += fb[0] - fa[0]
            iss += fb[1] - fa[1]
            icc += fb[2] - fa[2]
    kt, kn = cut.k_t_pa, cut.k_n_pa
    h = np.empty(p0.shape + (2, 2))
    h[..., 0, 0] = np.sum(-kt * isc - kn * iss, axis=-1)
    h[..., 0, 1] = np.sum(-kt * icc - kn * isc, axis=-1)
    h[..., 1, 0] = np.sum(kt * iss - kn * isc, axis=-1)
    h[..., 1, 1] = np.sum(kt * isc - kn * icc, axis=-1)
    return h / dphi_rad


# ---------------------------------------------------------------------------------------
# Structure
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModalSystem:
    """Relative tool–workpiece dynamics at the cutting point, pass plane (x, y).

    ``M q'' + C q' + K q = B F`` with ``F`` the force on the TOOL (N, pass frame) and
    ``r = B^T q`` the displacement of the tool relative to the workpiece (m). ``B`` is
    ``(n, 2)``: rows of tool coordinates carry ``+`` their cutting-point displacement per unit
    coordinate, rows of workpiece coordinates ``-`` theirs (the workpiece receives ``-F``).
    For mass-normalised workpiece modes ``q`` is in m sqrt(kg), ``M = I``, ``K = omega^2``,
    ``C = 2 zeta omega`` and ``B = -Phi^T`` with ``Phi`` (1/sqrt(kg)) the mode shapes at the
    cutting point; the ``_kg`` / ``_n_per_m`` names hold for physical coordinates."""

    mass_kg: np.ndarray  # (n, n)
    damping_n_s_per_m: np.ndarray  # (n, n)
    stiffness_n_per_m: np.ndarray  # (n, n)
    B: np.ndarray  # (n, 2)

    def __post_init__(self):
        m = np.atleast_2d(np.asarray(self.mass_kg, float))
        n = m.shape[0]
        for name in ("mass_kg", "damping_n_s_per_m", "stiffness_n_per_m"):
            a = np.atleast_2d(np.asarray(getattr(self, name), float))
            if a.shape != (n, n):
                raise ValueError(f"{name} must be ({n}, {n}), got {a.shape}")
            object.__setattr__(self, name, a)
        b = np.asarray(self.B, float).reshape(n, 2)
        object.__setattr__(self, "B", b)

    @property
    def n_dof(self) -> int:
        return self.mass_kg.shape[0]

    @classmethod
    def single_dof(cls, mass_kg: float, natural_freq_hz: float, zeta: float, axis: str = "x") -> "ModalSystem":
        """One tool oscillator along ``axis`` ('x' or 'y')."""
        w = TWO_PI * natural_freq_hz
        osc = (mass_kg, 2 * zeta * mass_kg * w, mass_kg * w * w)
        return cls.from_components(tool_x=osc if axis == "x" else None, tool_y=osc if axis == "y" else None)

    @classmethod
    def from_components(cls, tool_x=None, tool_y=None, workpiece_freqs_hz=(), workpiece_zetas=(),
                        workpiece_shapes=None) -> "ModalSystem":
        """Block-diagonal stack of the spindle–tool oscillators and the workpiece modes.

        ``tool_x``, ``tool_y``: ``(m_kg, c_n_s_per_m, k_n_per_m)`` of the tool per axis, or None
        (rigid). Workpiece: mass-normalised modes with natural frequencies (Hz), damping
        ratios and ``workpiece_shapes`` ``(2, n_modes)`` (1/sqrt(kg)), the modal displacement
        of the workpiece's cutting point in the pass plane (x, y)."""
        m, c, k, rows = [], [], [], []
        for j, osc in enumerate((tool_x, tool_y)):
            if osc is None:
                continue
            m.append(osc[0])
            c.append(osc[1])
            k.append(osc[2])
            rows.append(np.eye(2)[j])
        f = np.atleast_1d(np.asarray(workpiece_freqs_hz, float))
        if f.size:
            z = np.broadcast_to(np.asarray(workpiece_zetas, float), f.shape)
            shapes = np.asarray(workpiece_shapes, float).reshape(2, f.size)
            w = TWO_PI * f
            m.extend(np.ones(f.size))
            c.extend(2 * z * w)
            k.extend(w * w)
            rows.extend(-shapes.T)
        if not m:
            raise ValueError("no degree of freedom: give a tool oscillator or workpiece modes")
        return cls(np.diag(m), np.diag(c), np.diag(k), np.array(rows))


# ---------------------------------------------------------------------------------------
# The structure in balanced state coordinates, and the interval averages of H
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Structure:
    """Speed- and depth-independent matrices of a :class:`ModalSystem`: the state
    ``y = (q, q' / w_ref)`` (balanced, so that ``||A0 dt||`` is O(w dt), not O(w^2 dt)),
    ``y' = A0 y + a G(t) (s(t) - s(t - T))`` with ``s = c_hat y = U^T B^T q`` the part of the
    relative displacement the force sees (``U`` a basis of the range of ``B^T``)."""

    a0: np.ndarray  # (2n, 2n)
    w_ref_rad_s: float
    mb: np.ndarray  # (n, 2) M^-1 B
    b: np.ndarray  # (n, 2) B
    u: np.ndarray  # (2, r)
    c_hat: np.ndarray  # (r, 2n): s = c_hat y
    c_rate: np.ndarray  # (r, 2n): s' = c_rate y
    decay_rate_per_s: float  # max Re of the eigenvalues of A0 (< 0: the structure alone is stable)
    eig: tuple | None  # (lambda, V, V^-1) of A0 when V is well conditioned, else None

    def exp_weights(self, dt: float, polys):
        """``exp(A0 dt)`` and, for each polynomial ``p`` (ascending coefficients), the last
        ``n`` columns of ``W_p = int_0^dt exp(A0 (dt - u)) p(u / dt) du`` (the cutting term
        acts on the velocity rows only), eq. (8). From the eigen-decomposition of ``A0``
        (once per structure: ``W_p = V diag(w_p(lambda dt)) V^-1`` with scalar phi-functions)
        or, for a defective ``A0``, from :func:`phi_functions`. Entries of ``exp(A0 dt)``
        below 1e-13 of its largest are rounding of exact zeros (the kernel skips zeros)."""
        n = self.mb.shape[0]
        degree = max(len(p) for p in polys) - 1
        fact = np.cumprod([1.0] + list(range(1, degree + 1)))  # p!
        if self.eig is not None:
            lam, vec, vinv = self.eig
            phis = _phi_scalar(lam * dt, degree + 1)
            e0 = (vec * phis[0]) @ vinv
            wz = [dt * sum(c * fact[k] * phis[k + 1] for k, c in enumerate(p)) for p in polys]
            w = np.stack([((vec * z) @ vinv[:, n:]).real for z in wz])
            e0 = e0.real
        else:
            e = phi_functions(self.a0 * dt, degree + 1)
            e0 = e[0]
            w = np.stack([dt * sum(c * fact[k] * e[k + 1] for k, c in enumerate(p))[:, n:] for p in polys])
        e0 = np.where(np.abs(e0) > 1e-13 * np.abs(e0).max(), e0, 0.0)
        return np.ascontiguousarray(e0), w


def _phi_scalar(z, order: int):
    """``phi_0 .. phi_order`` of complex ``z`` (array): ``phi_0 = e^z``,
    ``phi_j(z) = int_0^1 e^(z (1 - s)) s^(j-1) / (j-1)! ds = sum_k z^k / (k + j)!``; by the series
    for ``|z| < 2`` (40 terms), else by ``phi_j = (phi_(j-1) - 1/(j-1)!) / z``."""
    z = np.asarray(z, complex)
    out = np.empty((order + 1,) + z.shape, complex)
    small = np.abs(z) < 2.0
    zs = np.where(small, z, 0.0)
    zl = np.where(small, 1.0, z)
    inv_fact = 1.0 / np.cumprod([1.0] + list(range(1, order + 41)))
    powers = zs[None] ** np.arange(40)[(slice(None),) + (None,) * z.ndim]
    rec = np.exp(zl)
    for j in range(order + 1):
        series = np.tensordot(inv_fact[j:j + 40], powers, axes=1)
        if j > 0:
            rec = (rec - inv_fact[j - 1]) / zl
        out[j] = np.where(small, series, rec)
    return out


def _structure(system: ModalSystem) -> _Structure:
    n = system.n_dof
    minv = np.linalg.inv(system.mass_kg)
    mk, mc = minv @ system.stiffness_n_per_m, minv @ system.damping_n_s_per_m
    w_ref = float(np.sqrt(np.max(np.abs(np.linalg.eigvals(mk))))) or 1.0
    w_svd, sv, _ = np.linalg.svd(system.B.T)
    rank = int(np.sum(sv > 1e-12 * max(sv.max(), 1e-300)))
    if rank == 0:
        raise ValueError("B is zero: the cut does not see the structure")
    u = w_svd[:, :rank]
    c_out = u.T @ system.B.T  # (r, n)
    a0 = np.zeros((2 * n, 2 * n))
    a0[:n, n:] = w_ref * np.eye(n)
    a0[n:, :n] = -mk / w_ref
    a0[n:, n:] = -mc
    c_hat = np.zeros((rank, 2 * n))
    c_hat[:, :n] = c_out
    c_rate = np.zeros((rank, 2 * n))
    c_rate[:, n:] = w_ref * c_out
    lam, vec = np.linalg.eig(a0)
    decay = float(np.max(lam.real))
    eig = (lam, vec, np.linalg.inv(vec)) if np.linalg.cond(vec) < 1e8 else None
    return _Structure(a0, w_ref, minv @ system.B, system.B, u, c_hat, c_rate, decay, eig)


def _interval_averages(spindle_speed_rpm: float, cut, intervals_per_period: int):
    """``(H_i (m, 2, 2), dt, engaged (m,))``: ``H`` averaged over each of the ``m`` intervals
    of the tooth period (closed form for a :class:`MillingCut`; for a pair
    ``(H_fn, n_teeth)`` a 16-point midpoint rule)."""
    if spindle_speed_rpm <= 0:
        raise ValueError("spindle speed must be positive")
    m = int(intervals_per_period)
    n_teeth = cut.n_teeth if isinstance(cut, MillingCut) else int(cut[1])
    dt = 60.0 / (n_teeth * spindle_speed_rpm) / m
    omega = TWO_PI * spindle_speed_rpm / 60.0
    phi0 = omega * dt * np.arange(m)
    if isinstance(cut, MillingCut):
        h = directional_average(phi0, omega * dt, cut)
    else:
        sub = (np.arange(16) + 0.5) / 16
        h = np.asarray(cut[0](phi0[:, None] + omega * dt * sub), float).mean(axis=1)
    return h, dt, np.any(h != 0.0, axis=(1, 2))


def _coupling(st: _Structure, h):
    """``g_i = M^-1 B H_i U / w_ref`` (m, n, r): the lower block of ``G`` on each interval."""
    return np.ascontiguousarray(np.einsum("ij,mjk,kl->mil", st.mb, h, st.u) / st.w_ref_rad_s)


def phi_functions(x, order: int):
    """``[E_0, ..., E_order]`` with ``E_0 = exp(x)`` and
    ``E_j = int_0^1 exp(x (1 - s)) s^(j-1) / (j-1)! ds`` (the phi-functions of exponential
    integrators), from one exponential of the block matrix
    ``[[x, I, 0, ...], [0, 0, I, ...], ..., [0, ..., 0]]`` (Van Loan 1978)."""
    ns = x.shape[0]
    k = order + 1
    big = np.zeros((k * ns, k * ns))
    big[:ns, :ns] = x
    for j in range(k - 1):
        big[j * ns:(j + 1) * ns, (j + 1) * ns:(j + 2) * ns] = np.eye(ns)
    e = scipy.linalg.expm(big)
    return [e[:ns, j * ns:(j + 1) * ns] for j in range(k)]


# ---------------------------------------------------------------------------------------
# The discretisations: one registered class each
# ---------------------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------------------
# Spectral radius and the critical depth
# ---------------------------------------------------------------------------------------


def chatter_method(name: str | None = None):
    """The registered discretisation ``name`` (an alias is fine; ``None``: the default)."""
    return CHATTER_METHODS.get(name or DEFAULT_METHOD)


@dataclass(frozen=True)
class _Speed:
    """One spindle speed discretised by one method: the spectral radius at any depth."""

    method: object
    speed_map: tuple
    rho0: float  # spectral radius at depth 0: exp(T max Re lambda(A0)), the same for every method

    def radius(self, depth_m: float):
        """(spectral radius, critical multiplier) of the monodromy matrix at ``depth_m``."""
        phi = self.method.monodromy(depth_m, self.speed_map)
        ev = np.linalg.eigvals(phi)
        k = int(np.argmax(np.abs(ev)))
        return float(abs(ev[k])), complex(ev[k])


def _at_speed(method, st: _Structure, spindle_speed_rpm: float, cut, intervals_per_period: int) -> _Speed:
    m = int(intervals_per_period)
    if m < method.min_intervals:
        raise ValueError(f"intervals_per_period {m}: this method needs at least {method.min_intervals}")
    h, dt, engaged = _interval_averages(spindle_speed_rpm, cut, m)
    return _Speed(method, method.speed_map(st, h, dt, engaged), float(np.exp(st.decay_rate_per_s * dt * m)))


_SECANT_SAFETY = 0.5
_MIN_STEP = 0.02
_NEAR = 0.1


def _kind(mu: complex) -> str:
    """'hopf' (complex critical multiplier), 'flip' (real negative) or 'fold' (real positive)."""
    if abs(mu.imag) > 1e-9 * abs(mu):
        return "hopf"
    return "flip" if mu.real < 0 else "fold"


def monodromy_spectral_radius(system: ModalSystem, spindle_speed_rpm: float, axial_depth_m: float, cut,
                              intervals_per_period: int = 40, return_eigenvalue: bool = False,
                              method: str | None = None):
    """Spectral radius of the monodromy matrix over one tooth period; below 1 means a stable
    cut. ``method``: a name in :data:`clampopt.registry.CHATTER_METHODS` (default 'fdm', the
    full discretisation, eqs. (6)-(9); 'sd0' the zeroth-order semi-discretisation, eqs. (4),
    (5)).

    ``cut``: a :class:`MillingCut` (``H`` averaged over each interval in closed form) or a pair
    ``(H_fn, n_teeth)`` with ``H_fn(phi_1_rad) -> (..., 2, 2)`` (averaged by a 16-point
    midpoint rule). With ``return_eigenvalue`` also returns the critical multiplier ``mu``
    (complex: Hopf / quasi-periodic chatter; real negative: period doubling)."""
    speed = _at_speed(chatter_method(method), _structure(system), spindle_speed_rpm, cut, intervals_per_period)
    rho, mu = speed.radius(axial_depth_m)
    return (rho, mu) if return_eigenvalue else rho


def small_gain_depth(system: ModalSystem, cut) -> float:
    """A depth (m) below which the cut is stable at every spindle speed, by the small-gain
    theorem (eq. (10)). With ``B = B U U^T`` the regenerative loop is
    ``s -> a (U^T H(t) U) (s(t) - s(t - T)) -> U^T G U``, ``G(iw) = B^T (K - w^2 M + i w C)^-1 B``
    the relative receptance at the cutting point; its gain is at most
    ``a sup_t ||U^T H U|| 2 ||U^T G U||_inf``, so the cut is stable for
    ``a < 1 / (2 sup_t ||U^T H U|| ||U^T G U||_inf)``. Both norms are sampled (``H`` at 4097
    angles a tooth pitch, ``G`` at 161 frequencies across each resonance and 400 between).
    0 for a structure that is not asymptotically stable, inf for a cut that never engages."""
    n_teeth = cut.n_teeth if isinstance(cut, MillingCut) else int(cut[1])
    phi = np.linspace(0.0, TWO_PI / n_teeth, 4097)
    if isinstance(cut, MillingCut):
        h = directional_coefficients(phi, cut.k_t_pa, cut.k_n_pa, cut.phi_st_rad, cut.phi_ex_rad, cut.n_teeth)
    else:
        h = np.asarray(cut[0](phi), float)
    st = _structure(system)
    h_sup = float(np.max(np.linalg.norm(st.u.T @ h @ st.u, ord=2, axis=(1, 2))))
    if h_sup == 0.0:
        return np.inf
    if st.decay_rate_per_s >= 0.0:  # the structure alone is not asymptotically stable: no bound
        return 0.0
    lam = np.linalg.eigvals(st.a0)
    lam = lam[lam.imag >= 0]
    w = [np.geomspace(max(np.abs(lam).min(), 1e-3) / 10, np.abs(lam).max() * 10, 400)]
    w += [abs(z.imag) + abs(z.real) * np.linspace(-8, 8, 161) for z in lam]
    w = np.concatenate(w)
    w = w[w >= 0]
    dyn = (system.stiffness_n_per_m[None] - w[:, None, None] ** 2 * system.mass_kg[None]
           + 1j * w[:, None, None] * system.damping_n_s_per_m[None])
    bu = system.B @ st.u  # (n, r)
    g = bu.T[None] @ np.linalg.solve(dyn, np.broadcast_to(bu, (len(w),) + bu.shape))  # U^T G U, (w, r, r)
    g_inf = float(np.max(np.linalg.norm(g, ord=2, axis=(1, 2))))
    return 1.0 / (2.0 * h_sup * g_inf)


def _refine(speed: _Speed, lo, r_lo, hi, r_hi, mu_hi, rtol):
    """The crossing of ``rho = 1`` inside ``[lo, hi]`` (``rho(lo) < 1 <= rho(hi)``) to a
    relative bracket width ``rtol``: regula falsi on ``rho - 1`` with the Illinois rule
    (the retained end's value halved when the same end moves twice), each trial kept
    ``0.45 rtol hi`` inside the bracket so that a trial next to the root closes the bracket
    from the other side. Returns (mid-bracket depth, multiplier at the unstable end, slope
    ``d rho / d a`` across the final bracket)."""
    f_lo, f_hi, side = r_lo - 1.0, r_hi - 1.0, 0
    while hi - lo > rtol * hi:
        margin = 0.45 * rtol * hi
        if hi - lo > 2.0 * margin:
            x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            x = min(max(x, lo + margin), hi - margin)
        else:
            x = 0.5 * (lo + hi)
        rho, mu = speed.radius(x)
        if rho < 1.0:
            lo, r_lo, f_lo = x, rho, rho - 1.0
            if side < 0:
                f_hi *= 0.5
            side = -1
        else:
            hi, r_hi, f_hi, mu_hi = x, rho, rho - 1.0, mu
            if side > 0:
                f_lo *= 0.5
            side = 1
    return 0.5 * (lo + hi), mu_hi, (r_hi - r_lo) / (hi - lo) if hi > lo else 0.0


def _first_look(speed: _Speed, depth_m, depth_max_m):
    """``(a, rho, mu)`` at ``a = min(depth_m, depth_max_m)``, after checking that the
    structure alone (depth 0) is asymptotically stable (else ValueError)."""
    if speed.rho0 >= 1.0 - 1e-9:
        raise ValueError(f"the structure alone is not asymptotically stable (rho = {speed.rho0:.6g} at depth 0)")
    a = min(depth_m, depth_max_m)
    rho, mu = speed.radius(a)
    return a, rho, mu


def _critical_depth(speed: _Speed, depth_max_m, rtol, depth_start_m, growth, depth_cold_m=None):
    """Lowest depth with spectral radius >= 1 (bracket walk up from ``depth_start_m``, then
    :func:`_refine`): ``(depth, kind, d rho / d a across the last bracket)``; ``(inf, 'none', 0)``
    when stable up to ``depth_max_m``.

    The walk is guided by the secant of ``rho(a)`` through the last two stable points: the
    next depth is the predicted crossing of ``rho = 1`` (times ``_SECANT_SAFETY``), at least
    ``_MIN_STEP`` and at most ``growth`` times the current depth, so the steps shrink where
    ``rho`` approaches 1 (e.g. below a narrow flip island); once the predicted crossing is
    within ``_NEAR`` of the depth, the step aims just beyond it. A start that is already unstable
    (warm start from a neighbouring speed) is kept as a cap and the walk restarts at
    ``depth_cold_m``."""
    a, rho, mu = _first_look(speed, depth_start_m, depth_max_m)
    rho0 = speed.rho0
    cap = None
    if rho >= 1.0 and depth_cold_m is not None and depth_cold_m < a:
        cap = (a, rho, mu)
        a = depth_cold_m
        rho, mu = speed.radius(a)
    if rho >= 1.0:
        lo, r_lo, hi = 0.0, rho0, a
    else:
        a_prev, r_prev, lo, r_lo = 0.0, rho0, a, rho
        while True:
            if lo >= depth_max_m:
                return np.inf, "none", 0.0
            slope = (r_lo - r_prev) / (lo - a_prev)
            step = lo * (growth - 1.0)
            if slope > 0:
                ahead = (1.0 - r_lo) / slope  # the secant's crossing of rho = 1
                if ahead < _NEAR * lo:  # close: aim just beyond it
                    step = min(step, ahead * 1.02 + 0.45 * rtol * lo)
                else:
                    step = min(step, max(_SECANT_SAFETY * ahead, lo * _MIN_STEP))
            hi = min(lo + step, depth_max_m)
            if cap is not None and hi >= cap[0]:
                hi, rho, mu = cap
                break
            rho, mu = speed.radius(hi)
            if rho >= 1.0:
                break
            a_prev, r_prev, lo, r_lo = lo, r_lo, hi, rho
    depth, mu, slope = _refine(speed, lo, r_lo, hi, rho, mu, rtol)
    return depth, _kind(mu), slope


def critical_depth(system: ModalSystem, spindle_speed_rpm: float, cut, intervals_per_period: int = 40,
                   depth_max_m: float = 0.05, rtol: float = 1e-4, depth_start_m: float | None = None,
                   growth: float = 1.5, return_kind: bool = False, method: str | None = None):
    """Critical axial depth (m) at one speed: the lowest depth where the spectral radius of
    the monodromy matrix reaches 1 (``method`` as in :func:`monodromy_spectral_radius`).

    Depth 0 must be stable (damped structure, else ValueError). From ``depth_start_m``
    (default :func:`small_gain_depth`, below which no speed is unstable) the depth is
    increased, by the secant prediction of ``rho = 1`` (half of it) and at most by the factor
    ``growth``, until unstable; the last stable/first unstable bracket is then closed to a
    relative width ``rtol`` by regula falsi (:func:`_refine`). Returns ``inf`` (kind 'none')
    when stable up to ``depth_max_m``. The stable set is assumed to start as
    ``[0, a_crit)``: an unstable band (flip island at low immersion) that the walk steps over
    is missed, which the secant steps make unlikely but do not exclude. With ``return_kind``
    also returns 'hopf' / 'flip' / 'fold' from the critical multiplier just above the
    boundary."""
    st = _structure(system)
    speed = _at_speed(chatter_method(method), st, spindle_speed_rpm, cut, intervals_per_period)
    cold = _cold_start(system, cut, depth_max_m)
    start = cold if depth_start_m is None else depth_start_m
    a, kind, _ = _critical_depth(speed, depth_max_m, rtol, start, growth, cold)
    return (a, kind) if return_kind else a


def _cold_start(system, cut, depth_max_m) -> float:
    """Where a walk without a better guess starts: :func:`small_gain_depth` (below it no
    speed is unstable), at least ``depth_max_m * 1e-6`` and at most ``depth_max_m``."""
    return min(max(small_gain_depth(system, cut), depth_max_m * 1e-6), depth_max_m)


def _continued_depth(speed: _Speed, guess_m, slope_per_m, depth_max_m, rtol, growth):
    """Critical depth by continuation from a neighbouring speed: ``rho`` at ``guess_m`` (the
    boundary extrapolated from the neighbours), then Newton steps on ``rho(a) = 1`` with the
    neighbour's slope ``d rho / d a`` (then the secant of the last two points), each aimed
    ``0.45 rtol`` beyond the predicted crossing so that it closes the bracket, at most a factor
    ``growth`` at a time (up from a stable guess, down from an unstable one, so the bracket's
    ends are always in order); then :func:`_refine`. Everything below the stable end of the
    bracket is taken to be stable, as it was at the neighbouring speed (an unstable band born
    between the two speeds is missed: :func:`stability_lobes` checks for that). Returns ``(depth, kind, slope)``; ``(inf, 'none', 0)`` when stable up to
    ``depth_max_m``."""
    a, rho, mu = _first_look(speed, guess_m, depth_max_m)
    slope = slope_per_m if slope_per_m > 0 else (rho - speed.rho0) / a
    lo = hi = None
    if rho < 1.0:
        lo, r_lo = a, rho
    else:
        hi, r_hi, mu_hi = a, rho, mu
    while lo is None or hi is None:
        if lo is not None and lo >= depth_max_m:
            return np.inf, "none", 0.0
        root = a - (rho - 1.0) / slope if slope > 0 else (a * growth if rho < 1.0 else a / growth)
        root = min(max(root, a / growth), a * growth)
        beyond = 0.45 * rtol * root
        x = min(root + beyond, depth_max_m) if rho < 1.0 else root - beyond
        r_x, mu_x = speed.radius(x)
        if abs(x - a) > 0 and r_x != rho:
            new_slope = (r_x - rho) / (x - a)
            if new_slope > 0:
                slope = new_slope
        a, rho, mu = x, r_x, mu_x
        if rho < 1.0:
            lo, r_lo = a, rho
        else:
            hi, r_hi, mu_hi = a, rho, mu
    depth, mu, slope = _refine(speed, lo, r_lo, hi, r_hi, mu_hi, rtol)
    return depth, _kind(mu), slope


def stability_lobes(system: ModalSystem, speeds_rpm, cut, intervals_per_period: int = 40,
                    depth_max_m: float = 0.05, rtol: float = 1e-3, growth: float = 1.5,
                    check_every: int = 10, progress=None, method: str | None = None):
    """Stability lobes: ``(critical depth (m) per speed, kind per speed)`` with kind in
    'hopf', 'flip', 'fold', 'none' (stable up to ``depth_max_m``, depth ``inf``).

    A speed next to a Hopf boundary is found by continuation from it
    (:func:`_continued_depth`, 2-6 evaluations of the spectral radius, 3.6 on average for the
    example); the first speed and those next to a flip boundary or to none are searched cold
    (:func:`critical_depth` from the small-gain depth, about 8 evaluations), since unstable
    flip bands (islands) can appear below a boundary from one speed to the next. Every ``check_every``-th speed and the last
    are also searched cold; if a check finds a lower boundary than the continuation, the
    diagram has islands the continuation cannot follow, and every speed is searched cold.
    ``check_every=1``: every speed cold. ``progress(text)``, when given, hears of every
    speed done."""
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    depth = np.empty(speeds.shape)
    kinds = np.empty(speeds.shape, dtype="<U4")
    meth = chatter_method(method)
    st = _structure(system)
    cold = _cold_start(system, cut, depth_max_m)
    check_every = max(int(check_every), 1)
    continued = np.zeros(speeds.shape, bool)
    slope, since_check, all_cold = 0.0, 0, check_every == 1
    for i in range(len(speeds)):
        speed = _at_speed(meth, st, speeds[i], cut, intervals_per_period)
        if all_cold or i == 0 or kinds[i - 1] != "hopf":
            depth[i], kinds[i], slope = _critical_depth(speed, depth_max_m, rtol, cold, growth, cold)
            since_check = 0
        else:
            guess = depth[i - 1]
            if continued[i - 1]:  # linear extrapolation of the boundary
                guess = min(max(2.0 * depth[i - 1] - depth[i - 2], depth[i - 1] / growth), depth[i - 1] * growth)
            depth[i], kinds[i], slope = _continued_depth(speed, guess, slope, depth_max_m, rtol, growth)
            continued[i] = True
            since_check += 1
            if since_check >= check_every or i == len(speeds) - 1:
                a, k, _ = _critical_depth(speed, depth_max_m, rtol, cold, growth, cold)
                since_check = 0
                if not np.isclose(a, depth[i], rtol=4 * rtol, atol=0.0):
                    all_cold = True
                    depth[i], kinds[i], continued[i] = a, k, False
                    for j in np.flatnonzero(continued):
                        depth[j], kinds[j], _ = _critical_depth(
                            _at_speed(meth, st, speeds[j], cut, intervals_per_period), depth_max_m, rtol, cold, growth,
                            cold)
                    continued[:] = False
        if progress is not None:
            progress(f"speed {i + 1} of {len(speeds)} ({speeds[i]:.0f} rpm)")
    return depth, kinds


# ---------------------------------------------------------------------------------------
# Zero-order (Altintas–Budak) estimate
# ---------------------------------------------------------------------------------------


def zero_order_min_depth(stiffness_n_per_m: float, zeta: float, k_t_pa: float, k_n_pa: float, n_teeth: int,
                         phi_st_rad: float = 0.0, phi_ex_rad: float = np.pi, axis: str = "x") -> float:
    """Absolute minimum critical depth (m) of the zero-order (Altintas–Budak) solution for a
    1-DOF structure along ``axis``: with the mean directional factor
    ``h_bar = -(1/T) int_0^T H_dd dt`` (``= N K_n / 4`` for slotting in x) and the extrema of
    the real part of the FRF ``Re G_min = -1/(4 k zeta (1 + zeta))``,
    ``Re G_max = 1/(4 k zeta (1 - zeta))`` (to first order in the frequency shift),
    ``a_min = -1 / (2 h_bar Re G)``: ``2 k zeta (1 + zeta) / h_bar`` for ``h_bar > 0``,
    ``2 k zeta (1 - zeta) / |h_bar|`` for ``h_bar < 0``, ``inf`` for ``h_bar = 0``."""
    cut = MillingCut(k_t_pa, k_n_pa, n_teeth, phi_st_rad, phi_ex_rad)
    d = {"x": 0, "y": 1}[axis]
    h_bar = -float(directional_average(0.0, TWO_PI / n_teeth, cut)[d, d])
    if h_bar > 0:
        return 2 * stiffness_n_per_m * zeta * (1 + zeta) / h_bar
    if h_bar < 0:
        return 2 * stiffness_n_per_m * zeta * (1 - zeta) / -h_bar
    return float("inf")


# ---------------------------------------------------------------------------------------
# The fixtured workpiece and the spindle–tool at a sampled position of a pass
# ---------------------------------------------------------------------------------------


def cutting_point_system(case, setup, dyn, position_index: int) -> ModalSystem:
    """Relative cutter–workpiece dynamics in the pass plane at a sampled tool position: the
    spindle–tool oscillators (workpiece axes, rotated into the pass frame) plus the rigid
    fixture modes at that position (contact springs at that moment's preloads, Rayleigh
    damping), each mode's cutting-point displacement taken from its mass-normalised shape."""
    from clampopt.model.cutting import pass_frame
    from clampopt.model.response import point_map

    p = position_index
    if setup.frames is not None:
        frame = setup.frames[p]
    else:
        frame = pass_frame(case.tool_path.pass_direction, case.tool_path.stripe_direction,
                           case.cutting.down_milling).rotation
    w2, phi = scipy.linalg.eigh(dyn.stiffness_matrix[p], setup.mass_matrix[p])
    omega = np.sqrt(np.maximum(w2, 0.0))
    zeta = case.damping.ratio(np.where(omega > 0, omega, 1.0))
    arm = setup.tool_position_m[p] - setup.masses[p].center_of_mass_m
    at_cut = (frame @ point_map(arm) @ phi)[:2]  # (2, 6) pass-frame displacement per mode
    axes = {"x": 0, "y": 1, "z": 2}
    m, c, k, rows = [], [], [], []
    for ax in case.spindle:
        direction = frame[:2, axes[ax.axis]]
        if np.linalg.norm(direction) < 1e-12:
            continue  # an axial tool mode does not see the pass-plane force
        m.append(ax.mass_kg)
        c.append(ax.damping_n_s_per_m)
        k.append(ax.stiffness_n_per_m)
        rows.append(direction)
    keep = omega > 0
    m.extend(np.ones(int(keep.sum())))
    c.extend(2 * zeta[keep] * omega[keep])
    k.extend(omega[keep] ** 2)
    rows.extend(-at_cut[:, keep].T)
    return ModalSystem(np.diag(m), np.diag(c), np.diag(k), np.array(rows))


def milling_cut(case, axial_depth_m=None, engagement=None) -> MillingCut:
    """The linear (regenerative) cutting model of the config: K_t, K_n = K_tc, K_rc; the
    immersion of the configuration, or of one sampled position's ``engagement`` (its arcs)."""
    cut = case.cutting
    if engagement is not None and not engagement.in_air:
        arcs = [tuple(map(float, a)) for a in engagement.arcs_rad]
        return MillingCut(cut.k_tc_pa, cut.k_rc_pa, cut.flutes, arcs[0][0], arcs[0][1], tuple(arcs[1:]))
    return MillingCut.from_immersion(cut.k_tc_pa, cut.k_rc_pa, cut.flutes, cut.radial_depth_m / cut.diameter_m,
                                     cut.down_milling)


@dataclass(frozen=True)
class ChatterResult:
    """Chatter verdict of a pass at its operating point."""

    position_index: np.ndarray  # sampled positions checked
    spectral_radius: np.ndarray  # per position
    kind: tuple  # critical multiplier per position: 'hopf', 'flip', 'fold'
    intervals_per_period: int
    method: str  # registered name in CHATTER_METHODS

    @property
    def max_spectral_radius(self) -> float:
        return float(np.max(self.spectral_radius))

    @property
    def stable(self) -> bool:
        return self.max_spectral_radius < 1.0


def pass_chatter(case, setup, dyn, positions=None, intervals_per_period: int | None = None,
                 method: str | None = None) -> ChatterResult:
    """Spectral radius of the monodromy matrix at the operating point (spindle speed, axial
    depth of the pass) at the start, middle and end of the pass (default), by ``method``
    (default: the configuration's ``analysis.chatter_method``)."""
    m = intervals_per_period or case.analysis.chatter_intervals
    name = CHATTER_METHODS.canonical(method or case.analysis.chatter_method)
    n = setup.n_positions
    idx = np.array(sorted({0, n // 2, n - 1})) if positions is None else np.atleast_1d(np.asarray(positions, int))
    cut = milling_cut(case)
    rho, kinds = [], []
    for p in idx:
        depth = setup.axial_depth_m
        if case.tool_path.source != "stripes":  # the engagement of each sampled position
            eng = setup.engagement[int(p)]
            if eng.in_air:
                rho.append(0.0)
                kinds.append("none")
                continue
            cut, depth = milling_cut(case, engagement=eng), eng.axial_depth_m
        system = cutting_point_system(case, setup, dyn, int(p))
        r, mu = monodromy_spectral_radius(system, case.cutting.spindle_speed_rpm, depth, cut, m,
                                          return_eigenvalue=True, method=name)
        rho.append(r)
        kinds.append(_kind(complex(mu)))
    return ChatterResult(idx, np.array(rho), tuple(kinds), m, name)


#: intervals a period of the fastest mode below which lobes are not resolved (measured on the
#: example, 'fdm' at 40 intervals against 160: above 3000 rpm (>= 6.7 a period of the 1200 Hz
#: tool mode) the depths agree within 0.9 %, between 1500 and 3000 rpm within 8.8 %, near
#: 1000 rpm (2.2 a period) they are 51 % off; the benchmark at 5000 rpm, 7.2 a period: 0.24 %)
RESOLVED_INTERVALS_PER_PERIOD = 6


def resolved_min_speed_rpm(system: ModalSystem, n_teeth: int, intervals_per_period: int) -> float:
    """The lowest spindle speed at which the intervals give ``RESOLVED_INTERVALS_PER_PERIOD``
    a period of the system's fastest mode: ``n = 6 f_max 60 / (N m)``. Below it a vibration of
    that mode spans fewer intervals and the lobes need more of them."""
    f_max_hz = float(np.max(np.abs(np.linalg.eigvals(_structure(system).a0)))) / TWO_PI
    return RESOLVED_INTERVALS_PER_PERIOD * f_max_hz * 60.0 / (n_teeth * intervals_per_period)


def pass_lobes(case, setup, dyn, speeds_rpm, position_index: int = 0, intervals_per_period: int | None = None,
               depth_max_m: float = 0.05, progress=None, method: str | None = None):
    """Stability lobes of the cutter and the fixtured workpiece at one sampled position
    (:func:`stability_lobes`; ``method`` default: the configuration's)."""
    m = intervals_per_period or case.analysis.chatter_intervals
    cut = milling_cut(case)
    if case.tool_path.source != "stripes":  # the immersion of that position (the first that cuts)
        cutting = [i for i, e in enumerate(setup.engagement) if not e.in_air]
        if cutting and setup.engagement[position_index].in_air:
            position_index = cutting[0]
        cut = milling_cut(case, engagement=setup.engagement[position_index])
    system = cutting_point_system(case, setup, dyn, position_index)
    return stability_lobes(system, speeds_rpm, cut, m, depth_max_m=depth_max_m, progress=progress,
                           method=method or case.analysis.chatter_method)
