"""The cut: the linear force law of one pass, its engagement and the directional matrix ``H``
of eq. (2) of :mod:`clampopt.checks.chatter` (instantaneous and averaged over an interval in closed form)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * np.pi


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

