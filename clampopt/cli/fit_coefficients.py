"""``clampopt fit-coefficients``: the six cutting coefficients of the linear-edge model from
mean forces measured at several feeds per tooth (docs/measured.md, *Cutting coefficients*)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from clampopt.cli._common import fail, writing


def fit_coefficients(forces: Path = typer.Argument(..., metavar="CSV", help="mean forces on the tool: columns "
                                                   "feed_per_tooth_mm, fx_n, fy_n (x feed, y normal) and fz_n"),
                     flutes: int = typer.Option(..., "--flutes", min=1, max=32, help="teeth of the test cutter"),
                     diameter_mm: float = typer.Option(..., "--diameter-mm", min=0.1, help="its diameter"),
                     axial_depth_mm: float = typer.Option(..., "--axial-depth-mm", min=0.001,
                                                          help="axial depth of the test cuts"),
                     radial_depth_mm: float = typer.Option(None, "--radial-depth-mm", min=0.001,
                                                           help="radial depth (default: the diameter, a slot)"),
                     milling: str = typer.Option("down", "--milling", help="down or up (a slot: either)"),
                     output: Path = typer.Option(Path("cutting-coefficients.yaml"), "-o", "--output",
                                                 help="the configuration snippet; beside it .png"),
                     plots: bool = typer.Option(True, "--plots/--no-plots", help="the regression's figure")) -> None:
    """Cutting and edge coefficients (tangential, radial, axial) by linear regression of the
    mean forces over the feed per tooth, with 95 % confidence intervals and R^2."""
    from clampopt.study.coefficients import CONFIG_FIELDS, CoefficientInputError, read_forces, snippet, trial_cut
    from clampopt.study.coefficients import fit_coefficients as regress

    if milling not in ("down", "up", "climb", "conventional"):
        fail(f"--milling {milling!r}: down (climb) or up (conventional)")
    radial = diameter_mm if radial_depth_mm is None else radial_depth_mm
    if radial > diameter_mm:
        fail(f"--radial-depth-mm {radial:g}: at most the diameter {diameter_mm:g} mm")
    cut = trial_cut(flutes, diameter_mm, axial_depth_mm, radial, milling in ("down", "climb"))
    try:
        fit = regress(read_forces(forces), cut)
    except CoefficientInputError as exc:
        fail(str(exc))
    typer.echo(f"{forces}: {len(fit.table.feed_per_tooth_m)} cuts; R^2 " +
               ", ".join(f"{a} {v:.4f}" for a, v in fit.r_squared.items()))
    for k, (field, factor) in CONFIG_FIELDS.items():
        v = fit.values[k]
        if np.isfinite(v):
            typer.echo(f"   {field:30s} {v * factor:10.4g} +- {fit.half_width_95[k] * factor:.3g} (95 %)")
    with writing(output):
        from clampopt.io.atomic import atomic_path

        with atomic_path(output) as tmp:
            tmp.write_text(snippet(fit))
        if plots:
            from clampopt.io.plots.coefficients import regression

            regression(output.with_suffix(".png"), fit)
    typer.echo(f"wrote {output}" + (f", {output.with_suffix('.png')}" if plots else ""))
