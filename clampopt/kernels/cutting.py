"""Milling force on the tool, linear-edge mechanistic model (docs/model.md Section 5).

Tooth ``j`` at angle ``phi_j = phi_1 + 2 pi j / N - lag_s`` (axial slice ``s`` of thickness
``dz_s`` with helix lag ``lag_s``), engaged when ``phi_st,i <= phi_j mod 2 pi <= phi_ex,i`` for
an arc ``i`` of the immersion (one arc for a stripe, several where the in-process workpiece
leaves material on both sides or in pieces: docs/model.md Section 9.5), cuts
``h_j = c sin(phi_j) + (rho_j - rho_(j-1)) + r_x sin(phi_j) + r_y cos(phi_j)`` (feed per
tooth ``c``, runout step, regenerative offset ``r``), zero when negative; a tooth whose
kinematic chip is positive but whose total chip is not has been thrown out of the cut by
vibration (by more than ``OUT_OF_CUT_CHIP`` of the feed) and carries no force at all;
``F_t = (K_tc h + K_te) dz``, ``F_r = (K_rc h + K_re) dz``, ``F_a = (K_ac h + K_ae) dz``;
on the tool ``F_x = sum(-F_t cos phi - F_r sin phi)``, ``F_y = sum(F_t sin phi - F_r cos phi)``,
``F_z = sum F_a`` (helix model only), pass frame.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


#: fraction of the feed per tooth the kinematic chip must exceed for a tooth without a total
#: chip to count as thrown out of the cut, losing its edge force too. At the arc ends the
#: kinematic chip vanishes and the edge force ends with the arc, as in the kinematic model: an
#: exit switched by a vanishing vibration would make the force discontinuous in the state and
#: excite a spurious defect of the size of one sample's edge-force impulse (measured on the
#: example: 0.6 um sustained, where the linear system decays by 0.8 a tooth period)
OUT_OF_CUT_CHIP = 0.1


class ToolParams(NamedTuple):
    """Cutter, cut and cutting coefficients (SI)."""

    feed_per_tooth_m: float
    n_teeth: int
    dz_m: np.ndarray  # (n_s,) axial slice thickness
    lag_rad: np.ndarray  # (n_s,) helix lag of each slice
    arcs_rad: np.ndarray  # (n_arcs, 2) engagement (start, exit) angles, rad; none: an air cut
    runout_step_m: np.ndarray  # (N,) rho_j - rho_(j-1)
    k_tc: float  # Pa
    k_rc: float
    k_ac: float
    k_te: float  # N/m
    k_re: float
    k_ae: float
    helix: bool  # axial force included


@njit(cache=True)
def tool_force(phi0, tool, scale, rx, ry, out):
    """Force on the tool (pass frame, into ``out`` (3,)) at tooth-1 angle ``phi0`` with the
    regenerative offset (rx, ry), times ``scale`` (entry ramp). Returns the number of engaged
    (tooth, slice) pairs whose kinematic chip is more than ``OUT_OF_CUT_CHIP`` of the feed per
    tooth and whose total chip is not: teeth that vibration has thrown out of the cut, which
    carry no force (nor their edge force)."""
    jumped = 0
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    two_pi = 2.0 * np.pi
    n_teeth = tool.n_teeth
    for s in range(tool.dz_m.shape[0]):
        dz = tool.dz_m[s]
        for j in range(n_teeth):
            phi = phi0 + two_pi * j / n_teeth - tool.lag_rad[s]
            ang = phi % two_pi
            engaged = False
            for a in range(tool.arcs_rad.shape[0]):
                if tool.arcs_rad[a, 0] <= ang <= tool.arcs_rad[a, 1]:
                    engaged = True
                    break
            if not engaged:
                continue
            sn = np.sin(phi)
            cs = np.cos(phi)
            h_kin = tool.feed_per_tooth_m * sn + tool.runout_step_m[j]
            h = h_kin + rx * sn + ry * cs
            if h <= 0.0 and h_kin > OUT_OF_CUT_CHIP * tool.feed_per_tooth_m:
                jumped += 1  # thrown out of the cut: no chip, no edge contact
                continue
            if h < 0.0:
                h = 0.0
            ft = (tool.k_tc * h + tool.k_te) * dz * scale
            fr = (tool.k_rc * h + tool.k_re) * dz * scale
            out[0] += -ft * cs - fr * sn
            out[1] += ft * sn - fr * cs
            if tool.helix:
                out[2] += (tool.k_ac * h + tool.k_ae) * dz * scale
    return jumped


def tool_force_reference(tool: ToolParams, phi1_rad, regen_m=None) -> np.ndarray:
    """Numpy reference of :func:`tool_force`, vectorised over tooth-1 angles ``phi1_rad``
    (n_t,); ``regen_m`` (n_t, 2) the regenerative offsets or None. Returns (n_t, 3).
    This is the formula :func:`clampopt.model.cutting.cutting_force_pass_frame` evaluates."""
    phi1 = np.atleast_1d(np.asarray(phi1_rad, float))
    pitch = 2 * np.pi * np.arange(tool.n_teeth) / tool.n_teeth
    force = np.zeros((phi1.shape[0], 3))
    for dz, lag in zip(tool.dz_m, tool.lag_rad):
        phi = phi1[..., None] + pitch - lag  # (n_t, N)
        ang = np.mod(phi, 2 * np.pi)
        engaged = np.zeros(ang.shape, bool)
        for st, ex in np.asarray(tool.arcs_rad).reshape(-1, 2):
            engaged |= (ang >= st) & (ang <= ex)
        s, c = np.sin(phi), np.cos(phi)
        h_kin = tool.feed_per_tooth_m * s + tool.runout_step_m
        h = h_kin if regen_m is None else h_kin + regen_m[:, 0:1] * s + regen_m[:, 1:2] * c
        engaged = engaged & ~((h <= 0.0) & (h_kin > OUT_OF_CUT_CHIP * tool.feed_per_tooth_m))  # thrown out of the cut
        h = np.where(engaged, np.maximum(h, 0.0), 0.0)
        ft = np.where(engaged, tool.k_tc * dz * h + tool.k_te * dz, 0.0)
        fr = np.where(engaged, tool.k_rc * dz * h + tool.k_re * dz, 0.0)
        force[:, 0] += np.sum(-ft * c - fr * s, axis=1)
        force[:, 1] += np.sum(ft * s - fr * c, axis=1)
        if tool.helix:
            fa = np.where(engaged, tool.k_ac * dz * h + tool.k_ae * dz, 0.0)
            force[:, 2] += np.sum(fa, axis=1)
    return force
