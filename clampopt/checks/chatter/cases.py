"""The case adapters: the relative cutter–workpiece dynamics of a fixtured workpiece at a
sampled position of a pass, the cut of the configuration, and the chatter verdict and lobes of a pass."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.checks.chatter.cut import TWO_PI, MillingCut
from clampopt.checks.chatter.lobes import _kind, critical_depth, monodromy_spectral_radius, stability_lobes
from clampopt.checks.chatter.system import ModalSystem, _structure
from clampopt.registry import CHATTER_METHODS


def cutting_point_system(case, setup, dyn, position_index: int) -> ModalSystem:
    """Relative cutter–workpiece dynamics in the pass plane at a sampled tool position: the
    spindle–tool oscillators (workpiece axes, rotated into the pass frame) plus the fixture
    modes at that position (contact springs at that moment's preloads; Rayleigh damping on the
    rigid body, the strain-energy blend on the reduced FE workpiece, of whose modes those up to
    the highest retained one: docs/model.md 4.5), each mode's cutting-point displacement taken
    from its mass-normalised shape."""
    from clampopt.model.response import modal_damping_ratio, position_frame

    p = position_index
    frame = position_frame(case, setup, p)
    w2, phi = scipy.linalg.eigh(dyn.stiffness_matrix[p], setup.mass_matrix[p])
    omega = np.sqrt(np.maximum(w2, 0.0))
    zeta = modal_damping_ratio(dyn, setup, w2, phi)  # Rayleigh on the rigid body
    at_cut = (frame @ setup.cut_point_map(p) @ phi)[:2]  # (2, n_q) pass-frame displacement per mode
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
    if setup.workpiece is not None:  # the reduced FE workpiece: the modes it retains (docs/model.md 4.5)
        keep &= omega <= 2 * np.pi * setup.workpiece.highest_retained_hz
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
    axial_depth_m: np.ndarray | None = None  # per position: the stripes' a_p, or a program's engagement (0: air)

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
    rho, kinds, depths = [], [], []
    for p in idx:
        depth = setup.axial_depth_m
        if case.tool_path.source != "stripes":  # the engagement of each sampled position
            eng = setup.engagement[int(p)]
            if eng.in_air:
                rho.append(0.0)
                kinds.append("none")
                depths.append(0.0)
                continue
            cut, depth = milling_cut(case, engagement=eng), eng.axial_depth_m
        system = cutting_point_system(case, setup, dyn, int(p))
        r, mu = monodromy_spectral_radius(system, case.cutting.spindle_speed_rpm, depth, cut, m,
                                          return_eigenvalue=True, method=name)
        rho.append(r)
        kinds.append(_kind(complex(mu)))
        depths.append(float(depth))
    return ChatterResult(idx, np.array(rho), tuple(kinds), m, name, np.array(depths))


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


def _lobe_system(case, setup, dyn, position_index: int):
    """``(ModalSystem, MillingCut)`` of the lobes at a sampled position: the configuration's
    immersion, or for a program the immersion of that position (the first that cuts)."""
    cut = milling_cut(case)
    if case.tool_path.source != "stripes":
        cutting = [i for i, e in enumerate(setup.engagement) if not e.in_air]
        if cutting and setup.engagement[position_index].in_air:
            position_index = cutting[0]
        cut = milling_cut(case, engagement=setup.engagement[position_index])
    return cutting_point_system(case, setup, dyn, position_index), cut


def pass_lobes(case, setup, dyn, speeds_rpm, position_index: int = 0, intervals_per_period: int | None = None,
               depth_max_m: float = 0.05, progress=None, method: str | None = None):
    """Stability lobes of the cutter and the fixtured workpiece at one sampled position
    (:func:`stability_lobes`; ``method`` default: the configuration's)."""
    m = intervals_per_period or case.analysis.chatter_intervals
    system, cut = _lobe_system(case, setup, dyn, position_index)
    return stability_lobes(system, speeds_rpm, cut, m, depth_max_m=depth_max_m, progress=progress,
                           method=method or case.analysis.chatter_method)


#: doubling the intervals changes a converged critical depth by at most this (relative)
LOBE_CONVERGENCE_RTOL = 0.01
#: speeds of a lobe diagram at which the convergence is measured
LOBE_CONVERGENCE_SPEEDS = 6


@dataclass(frozen=True)
class LobeConvergence:
    """The measured convergence of a lobe diagram in the intervals: at ``speeds_rpm`` (the
    lowest speed of the diagram, where a vibration spans the fewest intervals, and others spread
    geometrically up to the highest) the critical depth with ``intervals`` and with twice as
    many, ``change`` = |a_2m / a_m - 1| (0 where both are stable up to the depth limit)."""

    speeds_rpm: np.ndarray
    change: np.ndarray
    intervals: int
    rtol: float = LOBE_CONVERGENCE_RTOL

    @property
    def converged(self) -> bool:
        return bool(np.all(self.change <= self.rtol))

    @property
    def unresolved_below_rpm(self) -> float:
        """The highest checked speed whose depth changes by more than ``rtol`` (0: none): below
        it the lobes need more intervals."""
        bad = self.speeds_rpm[self.change > self.rtol]
        return float(bad.max()) if bad.size else 0.0


def lobe_convergence(case, setup, dyn, speeds_rpm, depths_m, position_index: int = 0,
                     intervals_per_period: int | None = None, depth_max_m: float = 0.05,
                     method: str | None = None, n_speeds: int = LOBE_CONVERGENCE_SPEEDS) -> LobeConvergence:
    """How far the lobes ``depths_m`` (from :func:`pass_lobes` at ``speeds_rpm``) are converged:
    the critical depth again with twice the intervals at ``n_speeds`` of the speeds. This is the
    criterion behind the lobe-accuracy note, measured rather than inferred from the fastest mode
    (:func:`resolved_min_speed_rpm`: a stiff mode that hardly moves the cutting point sets that
    bound far above where the lobes actually change: issue 29 reports a note 'below 13 290 rpm' on a
    500-8 000 rpm diagram that 40 -> 120 intervals changed by < 1 %)."""
    m = intervals_per_period or case.analysis.chatter_intervals
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    depths = np.atleast_1d(np.asarray(depths_m, float))
    idx = np.unique(np.round(np.geomspace(1, len(speeds), min(n_speeds, len(speeds)))).astype(int) - 1)
    system, cut = _lobe_system(case, setup, dyn, position_index)
    name = method or case.analysis.chatter_method
    change = []
    for i in idx:
        fine = critical_depth(system, float(speeds[i]), cut, 2 * m, depth_max_m, rtol=1e-4, method=name)
        coarse = depths[i]
        if not np.isfinite(fine) and not np.isfinite(coarse):
            change.append(0.0)
        elif not (np.isfinite(fine) and np.isfinite(coarse)):
            change.append(np.inf)
        else:
            change.append(abs(coarse / fine - 1.0))
    return LobeConvergence(speeds[idx], np.array(change), m)
