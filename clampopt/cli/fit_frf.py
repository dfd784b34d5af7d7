"""``clampopt fit-frf``: modal parameters of the spindle-tool modes from measured tap-test
FRFs (docs/measured.md): a configuration snippet, an HDF5 record and a figure."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from clampopt.cli._common import fail, writing

#: a fit that misses more than this (relative RMS over the band) is warned about
POOR_FIT = 0.10


def fit_frf(files: list[Path] = typer.Argument(..., metavar="FILE...", help="FRF files: UFF 58 (.uff, .unv), "
                                               "CutPro-style text (.frf, .txt) or CSV (.csv); one a direction"),
            direction: Optional[list[str]] = typer.Option(None, "--direction", help="x or y for each file in turn "
                                                          "(default: what the file says, else x, y in order)"),
            band: Optional[str] = typer.Option(None, "--band", help="F1-F2: the band fitted, Hz (default: the file's)"),
            modes: Optional[int] = typer.Option(None, "--modes", min=1, max=12,
                                                help="modes a direction (default: the stabilisation chart's)"),
            units: Optional[str] = typer.Option(None, "--units", help="the FRF's unit where the file does not say "
                                                "it, e.g. m/N, mm/N, m/s/N, m/s^2/N, g/N"),
            dataset: int = typer.Option(1, "--dataset", min=1, help="which FRF of a file with several (1: the first)"),
            config: Optional[Path] = typer.Option(None, "--config", help="a configuration: the chatter "
                                                   "cross-check at its cut (zero-order limit on the measured FRFs "
                                                   "against the fitted modes, and the discretisation)"),
            speeds: Optional[str] = typer.Option(None, "--speeds", help="RPM list for the cross-check (default: "
                                                 "the configuration's speed times 1, 2, 3.2, 4.6, 6)"),
            output: Path = typer.Option(Path("fitted-modes.yaml"), "-o", "--output",
                                        help="the configuration snippet; beside it .h5 and .png"),
            plots: bool = typer.Option(True, "--plots/--no-plots", help="the figure of the fit")) -> None:
    """Fit the spindle-tool modes of measured tool-tip FRFs (LSCF poles, stabilisation chart,
    real modal masses by least squares) and write them as a `spindle:` snippet."""
    from clampopt.frf.data import FrfInputError
    from clampopt.frf.fit import fit_modes
    from clampopt.frf.formats import read_frf
    from clampopt.frf.output import plot, snippet, write_h5

    dirs = list(direction or [])
    if dirs and len(dirs) != len(files):
        fail(f"--direction given {len(dirs)} times for {len(files)} files: once a file")
    for d in dirs:
        if d not in ("x", "y"):
            fail(f"--direction {d!r}: x or y (the pass-plane spindle-tool axes)")
    span = None
    if band is not None:
        try:
            lo, hi = (float(v) for v in band.split("-"))
        except ValueError:
            fail(f"--band {band!r}: F1-F2 in Hz, e.g. 200-5000")
        span = (lo, hi)
    fits = {}
    try:
        for i, path in enumerate(files):
            frfs = read_frf(path, units)
            if dataset > len(frfs):
                fail(f"{path}: --dataset {dataset}: the file holds {len(frfs)} FRF(s)")
            frf = frfs[dataset - 1]
            axis = dirs[i] if dirs else (frf.direction if frf.direction in ("x", "y") and frf.direction not in fits
                                         else ("x", "y")[min(i, 1)])
            if axis in fits:
                fail(f"{path}: direction {axis} given twice (give --direction for each file)")
            fit = fit_modes(frf, span, modes)
            if len(fits) and abs(fits[next(iter(fits))].band_hz[1] - fit.band_hz[1]) > 1e-6 * fit.band_hz[1] \
                    and span is None:
                fail(f"{path}: its frequency axis ends at {fit.band_hz[1]:g} Hz, the first file's at "
                     f"{fits[next(iter(fits))].band_hz[1]:g} Hz: give --band")
            if modes and len(fit.modes) < modes:
                typer.echo(f"warning: {axis}: --modes {modes}, but the stabilisation chart has {len(fit.modes)} "
                           f"column(s) in {fit.band_hz[0]:g}-{fit.band_hz[1]:g} Hz: {len(fit.modes)} fitted", err=True)
            fits[axis] = fit
    except FrfInputError as exc:
        fail(str(exc))
    for axis, fit in fits.items():
        typer.echo(f"{axis}: {fit.source} ({fit.form_read}), {fit.band_hz[0]:g}-{fit.band_hz[1]:g} Hz, "
                   f"{len(fit.modes)} mode(s), fit error {100 * fit.error:.2f} % RMS")
        for m in fit.modes:
            typer.echo(f"   {m.natural_frequency_hz:9.2f} Hz  zeta {m.damping_ratio:.4f}  k {m.stiffness_n_per_m:.4g} N/m"
                       f"  m {m.mass_kg:.4g} kg  error {100 * m.error:.2f} %  (stable at {m.stable_orders} orders)")
        if fit.error > POOR_FIT:
            typer.echo(f"warning: {axis}: the fit misses {100 * fit.error:.0f} % RMS of the FRF over "
                       f"{fit.band_hz[0]:g}-{fit.band_hz[1]:g} Hz: a mode left out (--modes) or a band to narrow "
                       "(--band); see the figure", err=True)
    rows = _cross_check(config, speeds, fits) if config is not None else []
    text = snippet(fits)
    h5 = output.with_suffix(".h5")
    with writing(output):
        from clampopt.io.atomic import atomic_path

        with atomic_path(output) as tmp:
            tmp.write_text(text)
        write_h5(h5, fits, " ".join(["clampopt", *sys.argv[1:]]), rows)
        if plots:
            plot(output.with_suffix(".png"), fits)
    typer.echo(f"wrote {output}, {h5}" + (f", {output.with_suffix('.png')}" if plots else ""))


def _cross_check(config: Path, speeds: str | None, fits):
    """The chatter cross-check's rows (printed; a warning where the fit's limit is off)."""
    from clampopt.cli._common import load
    from clampopt.frf.crosscheck import chatter_cross_check, fit_warnings

    case = load(config, quiet=True)
    try:
        rpm = [float(v) for v in speeds.split(",")] if speeds else \
            [case.cutting.spindle_speed_rpm * r for r in (1, 2, 3.2, 4.6, 6)]
    except ValueError:
        fail(f"--speeds {speeds!r}: spindle speeds in rpm, comma-separated, e.g. 2500,5000")
    if any(not r > 0 for r in rpm):
        fail(f"--speeds {speeds!r}: positive speeds")
    rows = chatter_cross_check(case, fits, rpm)
    typer.echo(f"chatter cross-check at {config}'s cut (pass 1, middle position, its clamp forces): critical depth, mm")
    typer.echo("     rpm   zero-order: measured FRF   fitted modes  (fit)   discretisation, fitted  (method)   at Hz")
    for r in rows:
        typer.echo(f"  {r.spindle_speed_rpm:6.0f}   {1e3 * r.zoa_measured_m:22.3f}   {1e3 * r.zoa_fitted_m:12.3f}"
                   f"  {100 * r.fit_difference:+5.1f} %   {1e3 * r.discretisation_fitted_m:22.3f}"
                   f"  {100 * r.method_difference:+6.1f} %   {r.chatter_frequency_hz:5.0f}")
    for line in fit_warnings(rows):
        typer.echo(f"warning: {line}", err=True)
    return rows
