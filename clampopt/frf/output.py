"""What ``clampopt fit-frf`` writes (docs/measured.md): the configuration snippet of the
fitted modes, the HDF5 record of the data, the fit and the stabilisation chart, and the
figure (measured against fitted magnitude and phase; the chart)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.frf.fit import ModalFit


def snippet(fits: dict[str, ModalFit]) -> str:
    """``spindle:`` with the fitted modes of each direction (a list of modes an axis), to
    paste into a configuration; each mode's source and error as a comment."""
    lines = ["# clampopt fit-frf: spindle-tool modes fitted to measured FRFs (docs/measured.md)", "spindle:"]
    for axis, fit in fits.items():
        lines.append(f"  {axis}:   # {fit.source}; band {fit.band_hz[0]:g}-{fit.band_hz[1]:g} Hz, "
                     f"fit error {100 * fit.error:.1f} % RMS")
        for m in fit.modes:
            lines.append(f"    - {{natural_frequency_hz: {m.natural_frequency_hz:.2f}, "
                         f"stiffness_n_per_m: {m.stiffness_n_per_m:.4g}, damping_ratio: {m.damping_ratio:.4f}}}"
                         f"   # error {100 * m.error:.1f} % near the mode")
    return "\n".join(lines) + "\n"


def write_h5(path, fits: dict[str, ModalFit], command_line: str, cross_check=()) -> None:
    """One group a direction: the measured and fitted receptance, the modes, the chart; the
    chatter cross-check's rows (``/chatter_cross_check``) when there are any."""
    import h5py

    from clampopt import __version__
    from clampopt.io.atomic import atomic_path
    from clampopt.io.results import put

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["command"] = command_line
        f.attrs["clampopt_version"] = __version__
        for axis, fit in fits.items():
            g = f.create_group(axis)
            g.attrs["source"] = fit.source
            g.attrs["form_read"] = fit.form_read
            put(g, "band_hz", np.array(fit.band_hz), "Hz")
            put(g, "frequency_hz", fit.frequency_hz, "Hz")
            put(g, "receptance_m_per_n", fit.receptance_m_per_n, "m/N", "measured (converted to receptance)")
            put(g, "fitted_m_per_n", fit.fitted_m_per_n, "m/N", "the modal fit")
            put(g, "error", fit.error, "1", "relative RMS of the fit over the band")
            put(g, "natural_frequency_hz", np.array([m.natural_frequency_hz for m in fit.modes]), "Hz")
            put(g, "damping_ratio", np.array([m.damping_ratio for m in fit.modes]), "1")
            put(g, "stiffness_n_per_m", np.array([m.stiffness_n_per_m for m in fit.modes]), "N/m")
            put(g, "modal_mass_kg", np.array([m.mass_kg for m in fit.modes]), "kg")
            put(g, "mode_error", np.array([m.error for m in fit.modes]), "1", "relative RMS near each mode")
            put(g, "residual_mass_kg", fit.residual_mass_kg, "kg", "lower residual (modes below the band)")
            put(g, "residual_stiffness_n_per_m", fit.residual_stiffness_n_per_m, "N/m",
                "upper residual (modes above the band)")
            c = g.create_group("stabilisation")
            put(c, "order", fit.orders, "1", "LSCF model order")
            put(c, "frequency_hz", fit.pole_frequency_hz, "Hz")
            put(c, "damping_ratio", fit.pole_damping_ratio, "1")
            put(c, "stable", fit.pole_stable, "", "stable against the order below")
        if cross_check:
            g = f.create_group("chatter_cross_check")
            put(g, "spindle_speed_rpm", np.array([r.spindle_speed_rpm for r in cross_check]), "rpm")
            put(g, "zero_order_measured_m", np.array([r.zoa_measured_m for r in cross_check]), "m",
                "zero-order critical depth on the measured FRFs")
            put(g, "zero_order_fitted_m", np.array([r.zoa_fitted_m for r in cross_check]), "m", "on the fitted modes")
            put(g, "discretisation_fitted_m", np.array([r.discretisation_fitted_m for r in cross_check]), "m",
                "full discretisation on the fitted modes")
            put(g, "chatter_frequency_hz", np.array([r.chatter_frequency_hz for r in cross_check]), "Hz")


def plot(path, fits: dict[str, ModalFit]) -> Path:
    """Per direction: |H| and phase, measured and fitted; the stabilisation chart."""
    from clampopt.io.plots.style import _figure, _save

    fig, axes = _figure(nrows=3, ncols=len(fits), figsize=(4.6 * len(fits), 8.0))
    for j, (axis, fit) in enumerate(fits.items()):
        f = fit.frequency_hz
        a0, a1, a2 = axes[0, j], axes[1, j], axes[2, j]
        a0.semilogy(f, np.abs(fit.receptance_m_per_n), "k.", ms=2, label="measured")
        a0.semilogy(f, np.abs(fit.fitted_m_per_n), "C1-", lw=1.2, label=f"fit ({100 * fit.error:.1f} % RMS)")
        a0.set_ylabel("|H| receptance (m/N)")
        a0.set_title(f"{axis}: {Path(fit.source.split(':')[0]).name}", fontsize=9)
        a0.legend(fontsize=7)
        a1.plot(f, np.degrees(np.angle(fit.receptance_m_per_n)), "k.", ms=2)
        a1.plot(f, np.degrees(np.angle(fit.fitted_m_per_n)), "C1-", lw=1.2)
        a1.set_ylabel("phase (deg)")
        st = fit.pole_stable
        a2.plot(fit.pole_frequency_hz[~st], fit.orders[~st], "o", mfc="none", mec="0.7", ms=3, label="pole")
        a2.plot(fit.pole_frequency_hz[st], fit.orders[st], "C0+", ms=5, label="stable")
        for m in fit.modes:
            for a in (a0, a1, a2):
                a.axvline(m.natural_frequency_hz, color="C3", lw=0.6, ls=":")
        a2.set_xlabel("frequency (Hz)")
        a2.set_ylabel("LSCF model order")
        a2.legend(fontsize=7)
        for a in (a0, a1, a2):
            a.set_xlim(*fit.band_hz)
    return _save(fig, path)
