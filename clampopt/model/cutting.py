"""Milling forces: linear-edge mechanistic model (docs/model.md Section 5, Altintas).

Pass frame ``(x_p, y_p, z_p)``: ``x_p`` the feed direction, ``y_p`` normal to it such that
the tooth angle ``phi``, measured clockwise from ``+y_p`` (seen from ``+z_p``), engages the
uncut material over ``[phi_st, phi_ex]``: down milling ``phi_st = arccos(2 a_e/D - 1)``,
``phi_ex = pi``; up milling ``phi_st = 0``, ``phi_ex = arccos(1 - 2 a_e/D)``. Down milling
puts the uncut material on the ``-y_p`` side, up milling on the ``+y_p`` side; the
workpiece frame's stripe direction (the uncut side) therefore fixes ``y_p`` and
``z_p = x_p x y_p`` (the spindle's sense of rotation).

Tooth ``j`` at angle ``phi_j = Omega t + 2 pi (j-1)/N`` (minus the helix lag
``2 z tan(beta)/D`` at height ``z`` of an axial slice) cuts a chip
``h_j = c sin(phi_j) + (rho_j - rho_(j-1)) + (dx sin(phi_j) + dy cos(phi_j))`` (runout
``rho``, regeneration ``d = r(t) - r(t - T)``), set to zero when negative, with
``F_t = K_tc a h + K_te a``, ``F_r = K_rc a h + K_re a``, ``F_a = K_ac a h + K_ae a``;
force on the tool ``F_x = sum(-F_t cos(phi) - F_r sin(phi))``,
``F_y = sum(F_t sin(phi) - F_r cos(phi))``, ``F_z = sum(F_a)`` (helix model only). The
workpiece receives the opposite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.kernels.cutting import ToolParams, tool_force_reference
from clampopt.model.case import Cutting


@dataclass(frozen=True)
class PassFrame:
    """Rows x_p, y_p, z_p of the pass frame in workpiece coordinates."""

    rotation: np.ndarray  # (3,3)

    def to_workpiece(self, force_pass):
        """Vectors (..., 3) in the pass frame -> workpiece frame."""
        return np.asarray(force_pass) @ self.rotation


def pass_frame(pass_direction: str, stripe_direction: str, down_milling: bool) -> PassFrame:
    """Pass frame of a tool path (see module docstring)."""
    axes = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0])}
    x_p = axes[pass_direction[1]] * (1 if pass_direction[0] == "+" else -1)
    uncut = axes[stripe_direction[1]] * (1 if stripe_direction[0] == "+" else -1)
    y_p = -uncut if down_milling else uncut
    z_p = np.cross(x_p, y_p)
    return PassFrame(np.stack([x_p, y_p, z_p]))


def engagement_angles(radial_depth_m: float, diameter_m: float, down_milling: bool) -> tuple[float, float]:
    """(phi_st, phi_ex) in rad."""
    ratio = min(max(radial_depth_m / diameter_m, 0.0), 1.0)
    if down_milling:
        return float(np.arccos(2 * ratio - 1)), float(np.pi)
    return 0.0, float(np.arccos(1 - 2 * ratio))


def tooth_angles(cut: Cutting, time_s, lag_rad=0.0):
    """phi_j(t) for every tooth, shape (..., N)."""
    omega = 2 * np.pi * cut.spindle_speed_rpm / 60.0
    pitch = 2 * np.pi * np.arange(cut.flutes) / cut.flutes
    return omega * np.asarray(time_s)[..., None] + pitch - lag_rad


def axial_slices(cut: Cutting, axial_depth_m: float):
    """(slice thickness (n_s,), lag angle (n_s,)) of the axial discretisation; one slice
    without lag when the helix model is off."""
    if not cut.helix_model or cut.helix_angle_rad == 0.0:
        return np.array([axial_depth_m]), np.array([0.0])
    n = cut.helix_slices
    dz = axial_depth_m / n
    z = (np.arange(n) + 0.5) * dz
    return np.full(n, dz), 2 * z * np.tan(cut.helix_angle_rad) / cut.diameter_m


def tool_params(cut: Cutting, axial_depth_m: float | None = None, engagement=None) -> ToolParams:
    """The cutter, cut and coefficients of ``cut`` as the bundle the force kernels take.
    ``engagement`` (:class:`clampopt.toolpath.source.Engagement`): the immersion arcs, axial
    depth and feed per tooth of one tool position (a G-code pass); None: the configuration's
    radial and axial depth (``axial_depth_m`` overrides the latter) and feed."""
    if engagement is not None:
        a_p, arcs, c = engagement.axial_depth_m, engagement.arcs_rad, engagement.feed_per_tooth_m
    else:
        a_p = cut.axial_depth_m if axial_depth_m is None else axial_depth_m
        arcs = np.array([engagement_angles(cut.radial_depth_m, cut.diameter_m, cut.down_milling)])
        c = cut.feed_per_tooth_m
    dz, lag = axial_slices(cut, a_p)
    runout = cut.runout_m - np.roll(cut.runout_m, 1)  # rho_j - rho_(j-1)
    return ToolParams(float(c), int(cut.flutes), np.ascontiguousarray(dz, float),
                      np.ascontiguousarray(lag, float), np.ascontiguousarray(np.reshape(arcs, (-1, 2)), float),
                      np.ascontiguousarray(runout, float),
                      float(cut.k_tc_pa), float(cut.k_rc_pa), float(cut.k_ac_pa), float(cut.k_te_n_per_m),
                      float(cut.k_re_n_per_m), float(cut.k_ae_n_per_m), bool(cut.helix_model))


def cutting_force_pass_frame(cut: Cutting, time_s, axial_depth_m: float | None = None, regen_m=None,
                             engagement=None):
    """Force on the TOOL in the pass frame, shape (n_t, 3) (the numpy formula
    :func:`clampopt.kernels.cutting.tool_force_reference`, which the compiled kernel
    :func:`clampopt.kernels.cutting.tool_force` is tested against).

    ``regen_m`` (n_t, 2): regenerative displacement ``r(t) - r(t - T)`` of tool minus
    workpiece in the pass frame (x_p, y_p); None for the kinematic (static-chip) force.
    ``engagement``: one tool position's immersion (see :func:`tool_params`)."""
    t = np.atleast_1d(np.asarray(time_s, float))
    omega = 2 * np.pi * cut.spindle_speed_rpm / 60.0
    if engagement is not None and engagement.in_air:
        return np.zeros((t.shape[0], 3))
    return tool_force_reference(tool_params(cut, axial_depth_m, engagement), omega * t, regen_m)


def mean_force_closed_form(cut: Cutting, axial_depth_m: float | None = None, arcs_rad=None,
                           feed_per_tooth_m: float | None = None) -> np.ndarray:
    """Average force on the tool over a tooth period (docs/model.md Section 5), pass frame (x, y):
    the sum over the immersion arcs (default: the configuration's one arc) of the closed-form
    integral over ``[phi_st, phi_ex]``."""
    a = cut.axial_depth_m if axial_depth_m is None else axial_depth_m
    n = cut.flutes
    c = cut.feed_per_tooth_m if feed_per_tooth_m is None else feed_per_tooth_m
    ktc, krc, kte, kre = cut.k_tc_pa, cut.k_rc_pa, cut.k_te_n_per_m, cut.k_re_n_per_m
    if arcs_rad is None:
        arcs_rad = [engagement_angles(cut.radial_depth_m, cut.diameter_m, cut.down_milling)]

    def fx(p):
        return (n * a * c / (8 * np.pi)) * (ktc * np.cos(2 * p) - krc * (2 * p - np.sin(2 * p))) + \
            (n * a / (2 * np.pi)) * (-kte * np.sin(p) + kre * np.cos(p))

    def fy(p):
        return (n * a * c / (8 * np.pi)) * (ktc * (2 * p - np.sin(2 * p)) + krc * np.cos(2 * p)) - \
            (n * a / (2 * np.pi)) * (kte * np.cos(p) + kre * np.sin(p))

    return sum((np.array([fx(p1) - fx(p0), fy(p1) - fy(p0)]) for p0, p1 in np.reshape(arcs_rad, (-1, 2))),
               np.zeros(2))


def revolution_times(cut: Cutting, steps_per_tooth: int) -> np.ndarray:
    """Sample times over one spindle revolution, ``steps_per_tooth`` per tooth period."""
    n = steps_per_tooth * cut.flutes
    return np.arange(n) * (cut.tooth_period_s / steps_per_tooth)


def position_cutting_force(cut: Cutting, time_s, frame_rows, engagement) -> np.ndarray:
    """Force on the WORKPIECE in the workpiece frame, (n_t, 3), at one sampled tool position
    with pass frame ``frame_rows`` (rows x_p, y_p, z_p) and its ``engagement``."""
    return -cutting_force_pass_frame(cut, time_s, engagement=engagement) @ np.asarray(frame_rows)
