"""``clampopt modal``: natural frequencies, damping and mode shapes of the fixture-workpiece system."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from clampopt.cli._common import (ConfigArg, ForcesOpt, NoPlotsOpt, OutOpt, library_errors, load, named_forces,
                                  parse_clamp_forces, registry_help, table, writing)
from clampopt.cli._progress import Progress
from clampopt.model.modal import FLEXIBLE_STAGES
from clampopt.registry import WORKPIECE_MODELS
from clampopt.runs._common import workpiece_model as workpiece_model_name
from clampopt.runs.modal import ModalRun, run_modal


def modal(config: Path = ConfigArg,
          pass_: str = typer.Option("first", "--pass", help="first, last, a pass number, or all (rigid sweep)"),
          clamp_forces: Optional[str] = ForcesOpt,
          modes: Optional[int] = typer.Option(None, "--modes", min=1, help="number of modes (default: config)"),
          model: Optional[str] = typer.Option(None, "--model", help=registry_help(WORKPIECE_MODELS)),
          workpiece_stiffness: str = typer.Option(
              "config", "--workpiece-stiffness",
              help="k_w in series in the rigid model: config (the file's), fe (from the FE mesh), or none"),
          quiet: bool = typer.Option(False, "--quiet", help="no progress display"),
          output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Natural frequencies, damping and mode shapes of the fixture-workpiece system."""
    case = load(config, quiet=quiet)
    forces = parse_clamp_forces(clamp_forces, case)
    with library_errors():
        flexible = workpiece_model_name(case, model) == "flexible"
    with library_errors(), Progress(len(FLEXIBLE_STAGES) if flexible else 1, "FE model:", quiet or not flexible,
                                    plain_notes=True) as bar:
        run = run_modal(case, pass_, forces, modes, model, workpiece_stiffness, progress=bar.step)
    path = Path(output or run.default_path())
    with writing(path):
        run.write(path)
        print_modal(run)
        if not no_plots:
            run.plot(path)
    typer.echo(f"wrote {path}")


def print_modal(run: ModalRun) -> None:
    from clampopt.model.dynamics import describe_rigid_mode

    case, res, sw = run.case, run.result, run.sweep
    fx = case.fixture
    typer.echo(f"{run.label}: {run.model} model, mass {res.mass.mass_kg:.3f} kg, clamp forces "
               f"{named_forces(fx.clamp_names, run.clamp_forces_n)}")
    if run.model == "flexible":
        w = res.extras["workpiece"]
        typer.echo(f"FE mesh: {w.mesh.n_elements} hexahedra, {w.n_dof} DOF, element size "
                   f"{w.element_size_m * 1e3:g} mm, patch half-size {w.patch_half_size_m * 1e3:g} mm")
    share = res.modes.contact_participation.sum(axis=2)
    rows = []
    for m in range(len(res.modes.frequencies_hz)):
        top = np.argsort(share[m])[::-1][:3]
        rows.append([str(m + 1), f"{res.modes.frequencies_hz[m]:.1f}", f"{res.modes.damping_ratio[m]:.4f}",
                     describe_rigid_mode(res.modes.shapes[m]) if run.model == "rigid" else "",
                     ", ".join(f"{fx.names[i]} {share[m, i]:.2f}" for i in top)])
    typer.echo(table(["mode", "f (Hz)", "zeta", "motion", "largest contact shares"], rows))
    ft = case.cutting.tooth_frequency_hz
    typer.echo(f"tooth-passing frequency {ft:.1f} Hz (harmonics {', '.join(f'{h * ft:.0f}' for h in range(1, 5))} Hz)")
    typer.echo("spindle-tool modes (uncoupled from the workpiece at rest): " + ", ".join(
        f"{a.axis} {a.natural_frequency_hz:g} Hz (k {a.stiffness_n_per_m:.3g} N/m, zeta {a.damping_ratio:g})"
        for a in case.spindle))
    kw = run.workpiece_local_stiffness_n_per_m
    if kw is not None:
        typer.echo("workpiece local stiffness from FE (N/m, x_i y_i z_i): " + "; ".join(
            f"{n} {kw[i, 0]:.3g} {kw[i, 1]:.3g} {kw[i, 2]:.3g}" for i, n in enumerate(fx.names)))
    if sw is not None:
        typer.echo(f"sweep over {len(sw.pass_index)} passes: first mode {sw.frequencies_hz[0, 0]:.1f} Hz at pass 1, "
                   f"{sw.frequencies_hz[-1, 0]:.1f} Hz at pass {sw.pass_index[-1]}")
