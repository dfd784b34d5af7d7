"""Regenerative chatter stability of milling: zeroth-order semi-discretisation and lobes.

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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.kernels.chatter import SDMap, monodromy

__all__ = [
    "MillingCut",
    "ModalSystem",
    "directional_coefficients",
    "directional_average",
    "monodromy_spectral_radius",
    "critical_depth",
    "stability_lobes",
    "zero_order_min_depth",
    "ChatterResult",
    "cutting_point_system",
    "milling_cut",
    "pass_chatter",
    "pass_lobes",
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
# Semi-discretisation
# ---------------------------------------------------------------------------------------

def _speed_setup(system: ModalSystem, spindle_speed_rpm: float, cut, intervals_per_period: int) -> SDMap:
    """Interval averages of ``H``, the system matrices in balanced coordinates
    ``(q, q' / w_ref)`` (so that ``||A dt||`` is O(w dt), not O(w^2 dt)) and exp(A0 dt)."""
    if spindle_speed_rpm <= 0:
        raise ValueError("spindle speed must be positive")
    m = int(intervals_per_period)
    if m < 2:
        raise ValueError("intervals_per_period must be at least 2")
    if isinstance(cut, MillingCut):
        n_teeth = cut.n_teeth
    else:
        n_teeth = int(cut[1])
    period = 60.0 / (n_teeth * spindle_speed_rpm)
    dt = period / m
    omega = TWO_PI * spindle_speed_rpm / 60.0
    phi0 = omega * dt * np.arange(m)
    if isinstance(cut, MillingCut):
        h = directional_average(phi0, omega * dt, cut)
    else:  # (callable H(phi_1) -> (..., 2, 2), n_teeth): midpoint rule, 16 points per interval
        fn = cut[0]
        sub = (np.arange(16) + 0.5) / 16
        h = np.asarray(fn(phi0[:, None] + omega * dt * sub), float).mean(axis=1)
    sysm = system
    n = sysm.n_dof
    minv = np.linalg.inv(sysm.mass_kg)
    mk, mc = minv @ sysm.stiffness_n_per_m, minv @ sysm.damping_n_s_per_m
    w_ref = float(np.sqrt(np.max(np.abs(np.linalg.eigvals(mk))))) or 1.0
    bt = sysm.B.T
    w_svd, sv, _ = np.linalg.svd(bt)
    rank = int(np.sum(sv > 1e-12 * max(sv.max(), 1e-300)))
    if rank == 0:
        raise ValueError("B is zero: the cut does not see the structure")
    u = w_svd[:, :rank]  # (2, r) basis of range(B^T)
    c_out = u.T @ bt  # (r, n)
    a0 = np.zeros((2 * n, 2 * n))
    a0[:n, n:] = w_ref * np.eye(n)
    a0[n:, :n] = -mk / w_ref
    a0[n:, n:] = -mc
    mb = minv @ sysm.B  # (n, 2)
    s_i = np.einsum("ij,mjk,lk->mil", mb, h, sysm.B) / w_ref  # M^-1 B H B^T / w_ref
    g_i = np.einsum("ij,mjk,kl->mil", mb, h, u) / w_ref  # M^-1 B H U / w_ref
    engaged = np.any(h != 0.0, axis=(1, 2))
    c_hat = np.zeros((rank, 2 * n))
    c_hat[:, :n] = c_out
    return SDMap(a0, np.ascontiguousarray(s_i), np.ascontiguousarray(g_i), engaged,
                 scipy.linalg.expm(a0 * dt), c_hat, float(dt))


def _radius(setup: SDMap, depth_m: float):
    """(spectral radius, critical eigenvalue) of the monodromy matrix."""
    phi = monodromy(float(depth_m), setup)
    ev = scipy.linalg.eigvals(phi, overwrite_a=True, check_finite=False)
    k = int(np.argmax(np.abs(ev)))
    return float(abs(ev[k])), complex(ev[k])


_SECANT_SAFETY = 0.5
_MIN_STEP = 0.02


def _kind(mu: complex) -> str:
    """'hopf' (complex critical multiplier), 'flip' (real negative) or 'fold' (real positive)."""
    if abs(mu.imag) > 1e-9 * abs(mu):
        return "hopf"
    return "flip" if mu.real < 0 else "fold"


def monodromy_spectral_radius(system: ModalSystem, spindle_speed_rpm: float, axial_depth_m: float, cut,
                              intervals_per_period: int = 40, return_eigenvalue: bool = False):
    """Spectral radius of the zeroth-order SD monodromy matrix over one tooth period
    (eqs. (4), (5)); below 1 means a stable cut.

    ``cut``: a :class:`MillingCut` (``H`` averaged over each interval in closed form) or a pair
    ``(H_fn, n_teeth)`` with ``H_fn(phi_1_rad) -> (..., 2, 2)`` (averaged by a 16-point
    midpoint rule). With ``return_eigenvalue`` also returns the critical multiplier ``mu``
    (complex: Hopf / quasi-periodic chatter; real negative: period doubling)."""
    setup = _speed_setup(system, spindle_speed_rpm, cut, intervals_per_period)
    rho, mu = _radius(setup, axial_depth_m)
    return (rho, mu) if return_eigenvalue else rho


def _critical_depth(setup: SDMap, depth_max_m, rtol, depth_start_m, growth, depth_cold_m=None):
    """Lowest depth with spectral radius >= 1 (bracket walk up from ``depth_start_m``, then
    bisection); ``(inf, 'none')`` when stable up to ``depth_max_m``.

    The walk is guided by the secant of ``rho(a)`` through the last two stable points: the
    next depth is the predicted crossing of ``rho = 1`` (times ``_SECANT_SAFETY``), at least
    ``_MIN_STEP`` and at most ``growth`` times the current depth, so the steps shrink where
    ``rho`` approaches 1 (e.g. below a narrow flip island). A start that is already unstable
    (warm start from a neighbouring speed) is kept as a cap and the walk restarts at
    ``depth_cold_m``."""
    rho0, _ = _radius(setup, 0.0)
    if rho0 >= 1.0 - 1e-9:
        raise ValueError(f"the structure alone is not asymptotically stable (rho = {rho0:.6g} at depth 0)")
    a = min(depth_start_m, depth_max_m)
    rho, mu = _radius(setup, a)
    cap = None
    if rho >= 1.0 and depth_cold_m is not None and depth_cold_m < a:
        cap, cap_mu = a, mu
        a = depth_cold_m
        rho, mu = _radius(setup, a)
    if rho >= 1.0:
        lo, hi = 0.0, a
    else:
        a_prev, r_prev, lo, r_lo = 0.0, rho0, a, rho
        while True:
            if lo >= depth_max_m:
                return np.inf, "none"
            slope = (r_lo - r_prev) / (lo - a_prev)
            step = lo * (growth - 1.0)
            if slope > 0:
                step = min(step, max(_SECANT_SAFETY * (1.0 - r_lo) / slope, lo * _MIN_STEP))
            hi = min(lo + step, depth_max_m)
            if cap is not None and hi >= cap:
                hi, rho, mu = cap, 1.0, cap_mu
                break
            rho, mu = _radius(setup, hi)
            if rho >= 1.0:
                break
            a_prev, r_prev, lo, r_lo = lo, r_lo, hi, rho
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        r_mid, mu_mid = _radius(setup, mid)
        if r_mid < 1.0:
            lo = mid
        else:
            hi, mu = mid, mu_mid
    return 0.5 * (lo + hi), _kind(mu)


def critical_depth(system: ModalSystem, spindle_speed_rpm: float, cut, intervals_per_period: int = 40,
                   depth_max_m: float = 0.05, rtol: float = 1e-4, depth_start_m: float | None = None,
                   growth: float = 1.5, return_kind: bool = False):
    """Critical axial depth (m) at one speed: the lowest depth where the spectral radius of
    the monodromy matrix reaches 1.

    Depth 0 must be stable (damped structure, else ValueError). From ``depth_start_m``
    (default ``depth_max_m / 1000``) the depth is increased, by the secant prediction of
    ``rho = 1`` (half of it) and at most by the factor ``growth``, until unstable; the last
    stable/first unstable bracket is then bisected to a relative width ``rtol``. Returns
    ``inf`` (kind 'none') when stable up to ``depth_max_m``. The stable set is assumed to
    start as ``[0, a_crit)``: an unstable band (flip island at low immersion) that the walk
    steps over is missed, which the secant steps make unlikely but do not exclude.
    With ``return_kind`` also returns 'hopf' / 'flip' / 'fold' from the critical multiplier
    just above the boundary. The exponentials depend on the depth (``A_i`` contains
    ``a_p H_i``); everything else is computed once per speed."""
    setup = _speed_setup(system, spindle_speed_rpm, cut, intervals_per_period)
    cold = depth_max_m / 1000.0
    start = cold if depth_start_m is None else depth_start_m
    a, kind = _critical_depth(setup, depth_max_m, rtol, start, growth, cold)
    return (a, kind) if return_kind else a


def stability_lobes(system: ModalSystem, speeds_rpm, cut, intervals_per_period: int = 40,
                    depth_max_m: float = 0.05, rtol: float = 1e-3, growth: float = 1.5,
                    warm_start: bool = False, progress=None):
    """Stability lobes: ``(critical depth (m) per speed, kind per speed)`` with kind in
    'hopf', 'flip', 'fold', 'none' (stable up to ``depth_max_m``, depth ``inf``).

    Every speed is an independent :func:`critical_depth` search from ``depth_max_m / 1000``.
    ``warm_start`` starts each walk at the previous speed's critical depth divided by
    ``growth^2`` instead (about half the evaluations, but a flip island below that start is
    missed: at low immersion a few speeds in a hundred then report the upper boundary).
    ``progress(text)``, when given, hears of every speed done."""
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    depth = np.empty(speeds.shape)
    kinds = np.empty(speeds.shape, dtype="<U4")
    cold = depth_max_m / 1000.0
    start = cold
    for i, n in enumerate(speeds):
        setup = _speed_setup(system, n, cut, intervals_per_period)
        depth[i], kinds[i] = _critical_depth(setup, depth_max_m, rtol, start, growth, cold)
        if progress is not None:
            progress(f"speed {i + 1} of {len(speeds)} ({n:.0f} rpm)")
        if warm_start and np.isfinite(depth[i]):
            start = depth[i] / growth ** 2
        else:
            start = cold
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

    @property
    def max_spectral_radius(self) -> float:
        return float(np.max(self.spectral_radius))

    @property
    def stable(self) -> bool:
        return self.max_spectral_radius < 1.0


def pass_chatter(case, setup, dyn, positions=None, intervals_per_period: int | None = None) -> ChatterResult:
    """Spectral radius of the monodromy matrix at the operating point (spindle speed, axial
    depth of the pass) at the start, middle and end of the pass (default)."""
    m = intervals_per_period or case.analysis.chatter_intervals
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
                                          return_eigenvalue=True)
        rho.append(r)
        kinds.append(_kind(complex(mu)))
    return ChatterResult(idx, np.array(rho), tuple(kinds), m)


def pass_lobes(case, setup, dyn, speeds_rpm, position_index: int = 0, intervals_per_period: int | None = None,
               depth_max_m: float = 0.05, progress=None):
    """Stability lobes of the cutter and the fixtured workpiece at one sampled position."""
    m = intervals_per_period or case.analysis.chatter_intervals
    cut = milling_cut(case)
    if case.tool_path.source != "stripes":  # the immersion of that position (the first that cuts)
        cutting = [i for i, e in enumerate(setup.engagement) if not e.in_air]
        if cutting and setup.engagement[position_index].in_air:
            position_index = cutting[0]
        cut = milling_cut(case, engagement=setup.engagement[position_index])
    system = cutting_point_system(case, setup, dyn, position_index)
    return stability_lobes(system, speeds_rpm, cut, m, depth_max_m=depth_max_m, progress=progress)
