"""The regenerative cut of the nonlinear arbiter (docs/model.md Section 7, check 4, and
Section 6): the spindle–tool modes and the chip from the relative tool–workpiece
displacement now and one tooth period ago, and what the time history says about chatter.

At a sampled tool position the arbiter integrates the rigid workpiece on its nonlinear
contacts (:mod:`clampopt.checks.nonlinear`) together with one oscillator per spindle–tool
axis (``m x'' + c x' + k x = e_a . F``, :class:`clampopt.model.dynamics.SpindleAxis`). The
relative displacement of tool and workpiece at the cutting point in the pass frame is

    r(t) = sum_a dir_a x_a(t) - [R P(arm) q(t)]_(x, y),                                (R1)

``R`` the pass frame's rows, ``P(arm)`` the rigid point map at the cutting point
(:func:`clampopt.model.response.point_map`). The force on the tool is the mechanistic force
of docs/model.md Section 5 with the regenerative chip

    h_j = c sin phi_j + (rho_j - rho_(j-1)) + (r(t) - r(t - T)) . (sin phi_j, cos phi_j),   (R2)

``T`` the tooth period, and no force at all from a tooth whose total chip is <= 0 while its
kinematic chip is positive (thrown out of the cut: :func:`clampopt.kernels.cutting.tool_force`).
The workpiece receives ``-F`` at the cutting point. Below the stability limit the response
settles to the tooth-periodic state of the kinematic force (``r(t) = r(t - T)``: the
regenerative term vanishes), which is the drive of the arbiter without regeneration; beyond
it the vibration grows until teeth leave the cut (a limit cycle).

What the history says (:class:`Regeneration`): the defect ``e(t) = |r(t) - r(t - T)|`` (with
runout, whose kinematic force repeats only every revolution, ``|r(t) - r(t - T_rev)|``) has,
in a cut that does not chatter, the decay of the slowest free vibration, ``rho^(t/T)`` with
``rho`` the monodromy spectral radius of the linearised system (docs/model.md Section 6).
Its per-revolution maxima ``E_k`` after the entry transient give the growth factor per tooth
period ``g = exp(s / N)``, ``s`` the least-squares slope of ``ln E_k`` over the second half
of the simulated revolutions (at least three). The time history chatters when ``g`` exceeds
``1 + GROWTH_TOLERANCE``, or when teeth are still thrown out of the cut in the last revolution
while the defect no longer decays (``g >= 1 - GROWTH_TOLERANCE``: the limit cycle). A decaying
entry transient may throw teeth out of a fine cut (feed per tooth of a few micrometres) for a
few revolutions: that is not chatter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.kernels.nonlinear import RegenSystem
from clampopt.model.cutting import tool_params

#: growth factor per tooth period above 1 that counts as growing vibration in the time
#: history (the linear stability boundary itself is the monodromy spectral radius's job)
GROWTH_TOLERANCE = 1e-3
#: defect maxima below this fraction of the largest relative displacement are round-off
DEFECT_FLOOR = 1e-11


def tool_omega_max_rad_per_s(case) -> float:
    """The fastest spindle–tool mode (rad/s; 0 without one): the arbiter's time step must
    resolve it."""
    return max((ax.omega_rad_per_s for ax in case.spindle), default=0.0)


def regen_system(case, setup, position_index: int, steps_per_rev: int, dt_s: float,
                 load_scale: float = 1.0) -> RegenSystem:
    """The :class:`~clampopt.kernels.nonlinear.RegenSystem` of a sampled position (R1, R2):
    its engagement, pass frame and cutting point, the spindle–tool modes of the
    configuration, the delay of one tooth period (``steps_per_rev`` must be a multiple of
    the flutes). ``load_scale`` scales the cut's axial slices (a deeper cut)."""
    from clampopt.model.response import position_frame

    p = int(position_index)
    cut = case.cutting
    if steps_per_rev % cut.flutes:
        raise ValueError(f"steps per revolution {steps_per_rev}: the regenerative delay needs a multiple of "
                         f"the {cut.flutes} flutes")
    tool = tool_params(cut, engagement=setup.engagement[p])
    tool = tool._replace(dz_m=np.ascontiguousarray(tool.dz_m * float(load_scale)))
    frame = position_frame(case, setup, p)
    to_pass = frame @ setup.cut_point_map(p)  # (3, n_q): q -> workpiece displacement at the cut, pass frame
    axes = {"x": 0, "y": 1, "z": 2}
    dirs, a_t, b_t, k_t = [], [], [], []
    for ax in case.spindle:
        d = frame[:, axes[ax.axis]]
        if np.linalg.norm(d[:2]) < 1e-12:
            continue  # an axial tool mode does not see the chip
        lhs = ax.mass_kg + 0.5 * dt_s * ax.damping_n_s_per_m
        dirs.append(d)
        a_t.append((ax.mass_kg - 0.5 * dt_s * ax.damping_n_s_per_m) / lhs)
        b_t.append(dt_s / lhs)
        k_t.append(ax.stiffness_n_per_m)
    force_map = -(to_pass.T)  # the workpiece receives -F (pass frame) at the cutting point
    return RegenSystem(True, tool, float(setup.spindle_omega_rad_per_s), np.ascontiguousarray(to_pass[:2]),
                       np.ascontiguousarray(force_map), np.ascontiguousarray(np.reshape(dirs, (-1, 3)), float),
                       np.asarray(a_t, float), np.asarray(b_t, float), np.asarray(k_t, float),
                       int(steps_per_rev // cut.flutes), bool(np.any(cut.runout_m != 0)))


@dataclass(frozen=True, eq=False)
class Regeneration:
    """What the regenerative arbiter's history says about chatter at one position (SI)."""

    defect_per_rev_m: np.ndarray  # (n_rev,) largest |r(t) - r(t - T)| (runout: - r(t - T_rev)) in each revolution
    out_of_cut_per_rev: np.ndarray  # (n_rev,) steps x teeth thrown out of the cut in each revolution
    growth_per_tooth: float  # g: growth factor of the defect per tooth period (nan: decayed to round-off)
    amplitude_m: float  # largest defect in the last revolution (the limit cycle's size when it chatters)
    relative_displacement_m: np.ndarray  # (n_h, 2) r(t), pass frame, decimated like the other histories
    tool_force_n: np.ndarray  # (n_h, 3) force on the tool, pass frame
    transient_revolutions: int
    decides: bool = True  # analysis.chatter: decide (the arbiter's verdict counts chatter)

    @property
    def teeth_out_of_cut(self) -> int:
        """Teeth (times steps) thrown out of the cut by vibration after the transient."""
        return int(self.out_of_cut_per_rev[self.transient_revolutions:].sum())

    @property
    def growing(self) -> bool:
        return bool(np.isfinite(self.growth_per_tooth) and self.growth_per_tooth > 1.0 + GROWTH_TOLERANCE)

    @property
    def decaying(self) -> bool:
        return bool(not np.isfinite(self.growth_per_tooth) or self.growth_per_tooth < 1.0 - GROWTH_TOLERANCE)

    @property
    def chatters(self) -> bool:
        """The time history chatters: the vibration grows, or it has stopped decaying with teeth
        still thrown out of the cut in the last revolution (a limit cycle). Teeth that the
        decaying entry transient throws out (a small feed per tooth) are not chatter."""
        return self.growing or (int(self.out_of_cut_per_rev[-1]) > 0 and not self.decaying)


def growth_per_tooth(defect_per_rev_m, transient_revolutions: int, flutes: int, floor_m: float) -> float:
    """``g = exp(s / N)`` from the per-revolution defect maxima after the transient (module
    docstring); nan when fewer than three of the fitted revolutions stand above ``floor_m``."""
    e = np.asarray(defect_per_rev_m, float)
    n = len(e)
    first = max(int(transient_revolutions), n // 2, 1)
    k = np.arange(first, n)
    keep = e[k] > floor_m
    if keep.sum() < 3:
        return float("nan")
    slope = np.polyfit(k[keep].astype(float), np.log(e[k][keep]), 1)[0]
    return float(np.exp(slope / flutes))


def regeneration_summary(case, rg: RegenSystem, histories, transient_revolutions: int) -> Regeneration:
    """:class:`Regeneration` from the integrator's outputs 8-12."""
    tooth_defect, rev_defect, out_of_cut, hist_r, hist_f = histories[7:12]
    defect = rev_defect if rg.runout else tooth_defect
    scale = float(np.max(np.abs(hist_r), initial=0.0))
    floor = DEFECT_FLOOR * max(scale, 1e-300)
    g = growth_per_tooth(defect, transient_revolutions, case.cutting.flutes, floor)
    return Regeneration(np.asarray(defect, float), np.asarray(out_of_cut), g, float(defect[-1]),
                        np.asarray(hist_r), np.asarray(hist_f), int(transient_revolutions),
                        bool(case.analysis.chatter_decides))
