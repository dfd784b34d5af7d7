"""``clampopt stability``: lift-off, slip and restraint over a pass (exit 0 stable, 3 unstable)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from clampopt.cli._common import (EXIT_UNSTABLE, ConfigArg, ForcesOpt, NoPlotsOpt, OutOpt, PassOpt, UncertaintyOpt,
                                  library_errors, load, named_forces, parse_clamp_forces, registry_help, table, writing)
from clampopt.cli.simulate import print_nonlinear
from clampopt.checks.chatter.deciding import CHATTER_OFF_WARNING
from clampopt.registry import CRITERIA
from clampopt.runs._common import verdict_text
from clampopt.runs.stability import deciding_checks_text, run_stability

CRITERION_HELP = registry_help(CRITERIA, "default: config; 'default' is liftoff-restraint")


def stability(config: Path = ConfigArg, pass_: str = PassOpt, clamp_forces: Optional[str] = ForcesOpt,
              criterion: Optional[str] = typer.Option(None, "--criterion", help=CRITERION_HELP),
              quasi_static: bool = typer.Option(False, "--quasi-static",
                                                help="static response to the instantaneous force (no inertia)"),
              uncertainty: Optional[Path] = UncertaintyOpt,
              output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Lift-off, slip and restraint checks at every contact over a pass (exit 0 stable, 3 unstable);
    with an uncertainty set, over the set."""
    case = load(config, uncertainty=uncertainty)
    with library_errors():
        run = run_stability(case, pass_, parse_clamp_forces(clamp_forces, case), criterion, quasi_static)
    path = Path(output or run.default_path())
    with writing(path):
        run.write(path)
        forces_text = named_forces(case.fixture.clamp_names, run.clamp_forces_n)
        typer.echo(f"pass {run.pass_index}: clamp forces {forces_text}"
                   f"{' (quasi-static)' if quasi_static else ''}, {run.setup.n_positions} tool positions")
        print_margins(case, run.margins, run.setup, run.chatter_limit)
        if run.harmonics is not None and run.harmonics.note():
            typer.echo(run.harmonics.note())
        if run.check is not None:
            typer.echo("nonlinear contact check (decides under the nonlinear criterion):")
            print_nonlinear(case, run.check, run.setup)
        if not no_plots:
            run.plot(path)
    typer.echo(f"wrote {path}")
    if not run.stable:
        raise typer.Exit(EXIT_UNSTABLE)


def print_margins(case, margins, setup, chatter_limit=None) -> None:
    """Per-contact table, restraint factor, chatter (with its advice when it chatters) and verdict."""
    fx = case.fixture
    rows = []
    for i, name in enumerate(fx.names):
        pos = setup.tool_position_m[margins.worst_position_index[i]]
        rows.append([name, f"{margins.liftoff_m[i] * 1e6:+.2f}", f"{margins.liftoff_ratio[i]:.3f}",
                     f"{margins.slip_n[i]:+.1f}", f"{margins.slip_ratio[i]:.3f}",
                     f"{margins.min_normal_force_n[i]:.1f}", f"{margins.yield_utilization[i]:.2f}",
                     f"{pos[0] * 1e3:.0f},{pos[1] * 1e3:.0f},{pos[2] * 1e3:.0f}"])
    typer.echo(table(["contact", "lift-off Delta_z (um)", "d_z/delta_z", "|Q|-muP (N)", "|Q|/muP",
                      "min P, Hertz law at linear d_z (N)", "P/P_y", "worst tool pos (mm)"], rows))
    rp = setup.tool_position_m[margins.restraint_position_index]
    typer.echo(f"restraint load factor {margins.restraint_load_factor:.3f} (>= 1 holds), lowest at tool "
               f"({rp[0] * 1e3:.0f}, {rp[1] * 1e3:.0f}, {rp[2] * 1e3:.0f}) mm")
    if np.any(margins.static_lifted):
        typer.echo("static lift-off under clamping alone at: " +
                   ", ".join(n for n, b in zip(fx.names, margins.static_lifted) if b))
    if not case.analysis.chatter_decides:
        typer.secho(f"warning: {CHATTER_OFF_WARNING}", err=True, fg="yellow")
    if margins.chatter_stable is not None:
        decides = "decides" if case.analysis.chatter_decides else "reported only (analysis.chatter: report)"
        ratio = ""
        if chatter_limit is not None and chatter_limit.max_depth_m < float("inf"):
            ratio = (f"; chatter-free up to a_p {chatter_limit.max_depth_m * 1e3:.2f} mm at "
                     f"{chatter_limit.spindle_speed_rpm:g} rpm (a_p/a_lim {chatter_limit.depth_ratio:.2f})")
        typer.echo(f"chatter ({decides}): spectral radius {margins.chatter_spectral_radius:.4f} "
                   f"({'chatter-free' if margins.chatter_stable else 'CHATTERS'}, margin "
                   f"{1 - margins.chatter_spectral_radius:.3f}){ratio}")
        if not margins.chatter_stable and chatter_limit is not None:
            for line in chatter_limit.lines():
                typer.echo(f"  {line}")
    typer.echo(f"verdict: {verdict_text(margins)}; the {margins.criterion} criterion decides by "
               f"{deciding_checks_text(margins.criterion)}")
