"""Command-line interface: a thin layer over the library (``main(argv)`` for tests).

Exit status: 0 success, 2 bad input (configuration or options), 3 unstable (stability),
4 infeasible (no clamp forces or no static equilibrium).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from . import plots, results
from .config import ConfigError, Study, load_config
from .statics import StaticInfeasibleError, solve_static, static_problem

EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 3
EXIT_INFEASIBLE = 4

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Minimum clamping forces for a fixtured workpiece under milling vibration.")


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def load(config: Path) -> Study:
    try:
        return load_config(config)
    except ConfigError as exc:
        fail(str(exc))


def parse_clamp_forces(text: Optional[str], study: Study) -> np.ndarray:
    """'F1,F2,...' in N -> array; default: the config's nominal clamp forces."""
    n = study.fixture.n_clamps
    if text is None:
        return study.fixture.nominal_clamp_forces_n.copy()
    try:
        values = np.array([float(v) for v in text.replace(" ", "").split(",") if v != ""])
    except ValueError:
        fail(f"--clamp-forces {text!r}: expected {n} comma-separated numbers in N, e.g. 6830,4330")
    if values.shape[0] != n or np.any(~np.isfinite(values)) or np.any(values <= 0):
        fail(f"--clamp-forces {text!r}: expected {n} positive forces in N "
             f"(clamps {', '.join(study.fixture.clamp_names)})")
    return values


def resolve_pass(study: Study, which: str) -> int:
    try:
        return study.resolve_pass(which)
    except ValueError as exc:
        fail(str(exc))


def _table(headers, rows) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    line = "  ".join(h.rjust(w) for h, w in zip(headers, widths))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(out)


@app.callback()
def _group() -> None:
    """Minimum clamping forces for a fixtured workpiece under milling vibration."""


ConfigArg = typer.Argument(..., exists=False, help="YAML configuration (see configs/pocket.yaml)")
PassOpt = typer.Option("first", "--pass", help="first, last or a pass number (1-based)")
ForcesOpt = typer.Option(None, "--clamp-forces", help="clamp forces in N, comma-separated (default: config)")
OutOpt = typer.Option(None, "-o", "--output", help="result file (default results/<stem>/pass-<k>/<command>.h5)")
NoPlotsOpt = typer.Option(False, "--no-plots", help="do not write plots")


@app.command()
def static(config: Path = ConfigArg, pass_: str = PassOpt, clamp_forces: Optional[str] = ForcesOpt,
           output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Contact forces and deformations produced by the clamps before the pass starts."""
    study = load(config)
    k = resolve_pass(study, pass_)
    forces = parse_clamp_forces(clamp_forces, study)
    mass = study.workpiece.at_pass(k)
    problem = static_problem(study.fixture, mass, study.gravity_m_per_s2)
    try:
        sol = solve_static(problem, forces)
    except StaticInfeasibleError as exc:
        fail(str(exc), EXIT_INFEASIBLE)
    path = output or results.default_path(study, k, "static")
    with results.result_file(path, study, "static", k) as f:
        results.write_workpiece(f, mass)
        results.write_static(f, sol)
    fx = study.fixture
    level, stripe = study.workpiece.tool_path.level_and_stripe(k)
    typer.echo(f"pass {k} (level {level}, stripe {stripe}): mass {mass.mass_kg:.3f} kg, centre of mass "
               f"({', '.join(f'{c * 1e3:.2f}' for c in mass.center_of_mass_m)}) mm, "
               f"{100 * mass.removed_volume_fraction:.2f} % removed")
    typer.echo(f"clamp forces: {', '.join(f'{n} {v:.1f} N' for n, v in zip(fx.clamp_names, forces))}")
    rows = []
    for i, name in enumerate(fx.names):
        rows.append([
            name, f"{sol.normal_force_n[i]:.1f}", f"{sol.tangential_force_n[i, 0]:.1f}",
            f"{sol.tangential_force_n[i, 1]:.1f}", f"{sol.friction_utilization[i]:.3f}",
            f"{sol.yield_utilization[i]:.2f}", f"{sol.normal_approach_m[i] * 1e6:.2f}",
            f"{sol.stiffness_n_per_m[i, 2]:.3g}",
        ])
    typer.echo(_table(["contact", "P (N)", "Q_x (N)", "Q_y (N)", "|Q|/muP", "P/P_y", "delta_z (um)", "k_z (N/m)"], rows))
    res = sol.equilibrium_residual
    typer.echo(f"complementary energy {sol.complementary_energy_j:.9g} J; equilibrium residual "
               f"{np.abs(res[:3]).max():.2e} N, {np.abs(res[3:]).max():.2e} N m")
    over = [n for n, u in zip(fx.names, sol.yield_utilization) if u > 1]
    if over:
        typer.echo(f"contact yield (21) exceeded at {', '.join(over)} (P_y = {fx.laws.yield_force_n.min():.0f} N; "
                   f"{'enforced' if fx.enforce_yield else 'reported only, contact_yield: report'})")
    if not no_plots:
        plots.static_forces(Path(path).with_suffix(".png"), fx.names, sol, fx.laws.friction_coefficient,
                            fx.laws.yield_force_n, title=f"{study.stem}: static contact forces, pass {k}")
    typer.echo(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit status.
    Usage errors (unknown option, missing argument) exit with status 2, as bad input."""
    try:
        app(args=argv, prog_name="clampopt", standalone_mode=True)
    except SystemExit as exc:
        return int(exc.code or 0) if not isinstance(exc.code, str) else 1
    return 0


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
