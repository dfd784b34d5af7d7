"""The chatter cross-check of a fit (docs/measured.md, *The chatter cross-check*): at a
configuration's cut, the zero-order chatter limit (:mod:`clampopt.checks.chatter.zoa`) on the
measured tool FRFs against the same on the fitted modes (the fit's own error, the same
method), and the time-domain full discretisation on the fitted modes beside them (the
method's: the zero-order solution averages the cut's directional matrix over a tooth period,
exact only where it is constant, as in a slot with three or more teeth)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.frf.fit import ModalFit

#: the measured FRF's zero-order limit and the fitted modes' differ by more than this: a warning
FIT_TOLERANCE = 0.03


@dataclass(frozen=True)
class CrossCheckRow:
    spindle_speed_rpm: float
    zoa_measured_m: float
    zoa_fitted_m: float
    discretisation_fitted_m: float
    chatter_frequency_hz: float  # of the measured FRF's limit
    fit_error_near: float  # the fit's relative RMS within 10 % of that frequency

    @property
    def fit_difference(self) -> float:
        return self.zoa_measured_m / self.zoa_fitted_m - 1.0

    @property
    def method_difference(self) -> float:
        return self.zoa_fitted_m / self.discretisation_fitted_m - 1.0


def fitted_case(case, fits: dict[str, ModalFit]):
    """``case`` with its spindle-tool modes replaced by the fitted ones (axes not fitted kept)."""
    from clampopt.io.config import modified

    spindle = {a: [{"natural_frequency_hz": m.natural_frequency_hz, "stiffness_n_per_m": m.stiffness_n_per_m,
                    "damping_ratio": m.damping_ratio} for m in fit.modes] for a, fit in fits.items()}
    return modified(case, {"spindle": spindle})


def chatter_cross_check(case, fits: dict[str, ModalFit], speeds_rpm, pass_index: int = 1,
                        clamp_forces_n=None, intervals: int = 120, discretisation: bool = True) -> list[CrossCheckRow]:
    """One row a speed at the middle sampled position of ``pass_index``, at ``clamp_forces_n``
    (default the configuration's; module docstring); ``discretisation`` False leaves the
    full discretisation out (nan), the fit's comparison alone."""
    from clampopt.checks.chatter import critical_depth, cutting_point_system, milling_cut
    from clampopt.checks.chatter.advice import dynamics_at
    from clampopt.checks.chatter.zoa import modal_receptance, zoa_critical_depth
    from clampopt.checks.stability import PassEvaluator
    from clampopt.io.config import modified
    from clampopt.model.response import position_frame

    base = fitted_case(case, fits)
    grid = next(iter(fits.values())).frequency_hz
    rows = []
    for rpm in speeds_rpm:
        c = modified(base, {"cutting": {"spindle_speed_rpm": float(rpm),
                                        "feed_rate_mm_per_s": base.cutting.feed_rate_m_per_s * 1e3 * rpm
                                        / base.cutting.spindle_speed_rpm}})
        ev = PassEvaluator(c, pass_index, "liftoff-restraint")
        p = ev.setup.n_positions // 2
        forces = np.asarray(c.fixture.nominal_clamp_forces_n if clamp_forces_n is None else clamp_forces_n, float)
        system = cutting_point_system(c, ev.setup, dynamics_at(c, ev.setup, forces), p)
        cut = milling_cut(c)
        fitted = modal_receptance(system, grid)
        frame = position_frame(c, ev.setup, p)
        tool_fit, tool_meas = np.zeros_like(fitted), np.zeros_like(fitted)
        axes = {"x": 0, "y": 1, "z": 2}
        w = 2 * np.pi * grid
        for ax in c.spindle:  # the fitted axes' modes, replaced below by their measurement
            if ax.axis in fits:
                d = frame[:2, axes[ax.axis]]
                tool_fit += np.einsum("i,j,w->wij", d, d, ax.frf_m_per_n(w))
        for a, fit in fits.items():
            d = frame[:2, axes[a]]
            tool_meas += np.einsum("i,j,w->wij", d, d, np.interp(grid, fit.frequency_hz, fit.receptance_m_per_n.real)
                                   + 1j * np.interp(grid, fit.frequency_hz, fit.receptance_m_per_n.imag))
        measured = fitted - tool_fit + tool_meas
        a_meas, f_meas = zoa_critical_depth(grid, measured, cut, rpm)
        a_fit, _ = zoa_critical_depth(grid, fitted, cut, rpm)
        a_fd = critical_depth(system, rpm, cut, intervals, rtol=1e-5) if discretisation else float("nan")
        near = np.abs(grid - f_meas) <= 0.1 * f_meas if np.isfinite(f_meas) else np.zeros(len(grid), bool)
        err = [np.linalg.norm((fit.fitted_m_per_n - fit.receptance_m_per_n)[near])
               / max(np.linalg.norm(fit.receptance_m_per_n[near]), 1e-300) for fit in fits.values() if near.any()]
        rows.append(CrossCheckRow(float(rpm), a_meas, a_fit, a_fd, f_meas, float(max(err)) if err else float("nan")))
    return rows


def fit_warnings(rows) -> list[str]:
    """One line a speed where the fit's zero-order limit is off the measured FRF's by more than
    :data:`FIT_TOLERANCE`, naming the band around the chatter frequency."""
    return [f"at {r.spindle_speed_rpm:.0f} rpm the fitted modes' chatter limit differs from the measured FRF's by "
            f"{100 * r.fit_difference:+.1f} % (more than {100 * FIT_TOLERANCE:g} %): the fit is poor at "
            f"{0.9 * r.chatter_frequency_hz:.0f}-{1.1 * r.chatter_frequency_hz:.0f} Hz (error "
            f"{100 * r.fit_error_near:.1f} % RMS there)" for r in rows if abs(r.fit_difference) > FIT_TOLERANCE]


def measured_warnings(case) -> list[str]:
    """:func:`fit_warnings` of a configuration that names measured FRFs (``frf_file``), at its
    own speed (pass 1, its clamp forces); none for typed modes."""
    if not case.measured_sha256:
        return []
    rows = chatter_cross_check(case, measured_fits(case), [case.cutting.spindle_speed_rpm], discretisation=False)
    return fit_warnings(rows)


def measured_fits(case) -> dict[str, ModalFit]:
    """The fits of a loaded configuration's measured axes (``spindle.<axis>.frf_file``), by axis."""
    from clampopt.frf.fit import measured_fit
    from clampopt.io.build import config_relative
    from clampopt.io.schema import MeasuredAxisSpec

    out = {}
    for axis, sha in case.measured_sha256:
        spec = getattr(case.spec.spindle, axis)
        if isinstance(spec, MeasuredAxisSpec):
            out[axis] = measured_fit(config_relative(spec.frf_file, case.source), sha, spec)
    return out
