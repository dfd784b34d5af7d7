"""The structure: :class:`ModalSystem` (eq. (3) of :mod:`clampopt.checks.chatter`), its
speed- and depth-independent state matrices ``A0``, ``G`` in balanced coordinates, the
phi-functions of eq. (8) and the interval averages of ``H`` the discretisations use."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.checks.chatter.cut import TWO_PI, MillingCut, directional_average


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
