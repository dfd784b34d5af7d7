"""``clampopt static``: contact forces and deformations from the clamps before a pass."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from clampopt.cli._common import (ConfigArg, ForcesOpt, NoPlotsOpt, OutOpt, PassOpt, library_errors, load,
                                  parse_clamp_forces, table, writing)
from clampopt.runs.static import StaticRun, run_static


def static(config: Path = ConfigArg, pass_: str = PassOpt, clamp_forces: Optional[str] = ForcesOpt,
           output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Contact forces and deformations produced by the clamps before the pass starts."""
    case = load(config)
    with library_errors():
        run = run_static(case, pass_, parse_clamp_forces(clamp_forces, case))
    path = output or run.default_path()
    with writing(path):
        run.write(path)
        print_static(run)
        if not no_plots:
            run.plot(path)
    lifted = [n for n, z in zip(run.case.fixture.names, run.zero_preload) if z]
    if lifted:
        typer.echo(f"warning: locator{'s' if len(lifted) > 1 else ''} {', '.join(lifted)} carr"
                   f"{'y' if len(lifted) > 1 else 'ies'} no preload under clamping alone (the clamps do not press "
                   "the workpiece onto them): a cutting force away from them lifts it off", err=True)
    typer.echo(f"wrote {path}")


def print_static(run: StaticRun) -> None:
    fx, sol, mass, k = run.case.fixture, run.solution, run.mass, run.pass_index
    typer.echo(f"pass {k} ({run.case.workpiece.tool_path.pass_label(k)}): mass {mass.mass_kg:.3f} kg, centre of mass "
               f"({', '.join(f'{c * 1e3:.2f}' for c in mass.center_of_mass_m)}) mm, "
               f"{100 * mass.removed_volume_fraction:.2f} % removed")
    typer.echo(f"clamp forces: {', '.join(f'{n} {v:.1f} N' for n, v in zip(fx.clamp_names, run.clamp_forces_n))}")
    rows = [[name, f"{sol.normal_force_n[i]:.1f}", f"{sol.tangential_force_n[i, 0]:.1f}",
             f"{sol.tangential_force_n[i, 1]:.1f}", f"{sol.friction_utilization[i]:.3f}",
             f"{sol.yield_utilization[i]:.2f}", f"{sol.normal_approach_m[i] * 1e6:.2f}",
             f"{sol.stiffness_n_per_m[i, 2]:.3g}"] for i, name in enumerate(fx.names)]
    typer.echo(table(["contact", "P (N)", "Q_x (N)", "Q_y (N)", "|Q|/muP", "P/P_y", "delta_z (um)", "k_z (N/m)"],
                     rows))
    res = sol.equilibrium_residual
    typer.echo(f"complementary energy {sol.complementary_energy_j:.9g} J; equilibrium residual "
               f"{np.abs(res[:3]).max():.2e} N, {np.abs(res[3:]).max():.2e} N m")
    if run.over_yield:
        typer.echo(f"contact yield (21) exceeded at {', '.join(run.over_yield)} (P_y = "
                   f"{fx.laws.yield_force_n.min():.0f} N; "
                   f"{'enforced' if fx.enforce_yield else 'reported only, contact_yield: report'})")
