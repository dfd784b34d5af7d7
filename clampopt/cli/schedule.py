"""``clampopt schedule``: collect the passes' optimize.h5 into the clamping schedule (exit 6
when some pass of the range has no result, exit 2 when the results were computed from
different inputs)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from clampopt.cli._common import (EXIT_MISSING_PASSES, ConfigArg, NoPlotsOpt, OutOpt, UncertaintyOpt, fail,
                                  library_errors, load, named_forces, writing)
from clampopt.checks.chatter.deciding import CHATTER_OFF_WARNING
from clampopt.runs.optimize import parse_pass_range
from clampopt.io import schedule_file
from clampopt.runs.schedule import (MissingPassesError, MixedInputsError, compact_ranges, default_steps, ranges_text,
                                    run_schedule, shop_floor_schedule)


def schedule(config: Path = ConfigArg,
             pass_: str = typer.Option("all", "--pass",
                                       help="passes of the schedule: all, N or a range A-B (a partial study)"),
             accept_mixed: bool = typer.Option(False, "--accept-mixed",
                                               help="build the schedule even when the pass results were computed "
                                                    "from different configurations or options"),
             steps: Optional[int] = typer.Option(None, "--steps", min=0,
                                                 help="step schedule of at most this many force settings, plus the "
                                                      "constant forces, each verified at every pass it covers "
                                                      "(default: one per level; 0: none)"),
             safety_factor: Optional[float] = typer.Option(
                 None, "--safety-factor",
                 help="factor on the maximum of the answers that a step starts from (default 1: with an uncertainty "
                      "set the answers and the steps are certified over it; without one, say 1 to accept no margin)"),
             uncertainty: Optional[Path] = UncertaintyOpt,
             workers: int = typer.Option(2, "--workers", min=1, help="processes verifying the steps"),
             output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Collect the passes' optimize.h5 into the clamping schedule (schedule.h5, schedule.csv
    and the plot): the per-pass answers, a step schedule and the constant forces, verified.
    Exit 6 when a pass of the range has no result yet, 2 when the results' inputs differ."""
    case = load(config, uncertainty=uncertainty)
    with library_errors():
        passes = parse_pass_range(case, pass_)
    no_margin = safety_factor is None and case.uncertainty is None
    safety_factor = 1.0 if safety_factor is None else safety_factor
    try:
        run = run_schedule(case, passes=passes, accept_mixed=accept_mixed)
    except MissingPassesError as exc:
        cmds = "; ".join(f"clampopt optimize {config} --pass {r} --skip-existing" for r in compact_ranges(exc.missing))
        make = f"make all-passes CONFIG={config} PASSES={pass_}" if pass_ != "all" else f"make all-passes CONFIG={config}"
        fail(f"{exc}; compute them with `{cmds}` (or `{make}`)", EXIT_MISSING_PASSES)
    except MixedInputsError as exc:
        fail(f"{exc}\nrecompute them with `clampopt optimize {config} --pass {pass_} --skip-existing` and the "
             "options of the study (passes whose inputs match are reused), or pass --accept-mixed")
    path = Path(output or run.default_path())
    n_steps = default_steps(case, passes) if steps is None else steps
    if n_steps > 0 and bool(run.stable.all()):
        typer.echo(f"verifying a step schedule of at most {n_steps} steps and the constant forces at every pass "
                   f"({run.rows[0]['criterion']} criterion, {workers} processes)", err=True)
        with library_errors():
            run = shop_floor_schedule(run, n_steps, safety_factor, workers, schedule_file.read_schedule_checks(path),
                                      lambda text: typer.echo(text, err=True))
    elif n_steps > 0:
        typer.echo(f"no step schedule: {int((~run.stable).sum())} passes have no stable answer", err=True)
    chatter = [r["pass_index"] for r in run.rows if r["limiting_check"] in ("chatter", "nonlinear chatter")
               and not r["stable"]]
    if chatter:
        typer.secho(f"{len(chatter)} passes chatter for every clamp force within the bounds (unstable): pass "
                    f"{ranges_text(chatter)}; their optimize.h5 (/optimize/chatter_limit) give the chatter-free "
                    "depth and spindle speeds", err=True, fg="red")
    if not case.analysis.chatter_decides:
        typer.secho(f"warning: {CHATTER_OFF_WARNING}", err=True, fg="yellow")
    if no_margin and run.steps is not None:
        typer.secho("warning: safety factor 1 and no uncertainty set: the steps sit on the answers' limits with no "
                    "margin for inputs that are off; give an uncertainty set (docs/robustness.md) or "
                    "--safety-factor 1 to say so", err=True, fg="yellow")
    with writing(path):
        run.write(path)
        if not no_plots:
            run.plot(path)
    for lv, mean_n in run.level_means_n().items():
        typer.echo(f"level {lv:2d}: mean clamp forces " + named_forces(case.fixture.clamp_names, mean_n))
    if run.steps is not None:
        print_shop_floor(run)
    rho = np.array([r.get("chatter_spectral_radius", np.nan) for r in run.rows], float)
    if np.any(np.isfinite(rho)):
        typer.echo(f"chatter at the answers: largest spectral radius {np.nanmax(rho):.3f} (margin "
                   f"{1 - np.nanmax(rho):.3f}, pass {run.rows[int(np.nanargmax(rho))]['pass_index']})")
    typer.echo(f"{run.stable.sum()} of {len(run.rows)} passes stable; wrote {path}"
               + (f" and {path.with_suffix('.csv')}" if run.steps is not None else ""))


def print_shop_floor(run) -> None:
    """The step schedule and the constant forces, with their verification."""
    names = run.case.fixture.clamp_names
    n_ok = sum(seg.verified for seg in run.steps)
    typer.echo(f"step schedule: {len(run.steps)} steps ({n_ok} verified at every pass they cover; safety factor "
               f"{run.safety_factor:g}):")
    for i, seg in enumerate(run.steps, 1):
        typer.echo(f"  step {i:2d}: passes {seg.first_pass:3d}-{seg.last_pass:3d}  "
                   f"{named_forces(names, seg.clamp_forces_n)}  |F| {seg.norm_n:.0f} N  " + _verdict(seg))
    c = run.constant
    typer.echo(f"constant forces for passes {c.first_pass}-{c.last_pass}: {named_forces(names, c.clamp_forces_n)}  "
               f"|F| {c.norm_n:.0f} N  " + _verdict(c))


def _verdict(seg) -> str:
    if seg.verified:
        return "holds at every pass" + (f" (raised {seg.raises} x 5 %)" if seg.raises else "")
    return f"NOT verified: fails at pass {ranges_text(seg.failing_passes)} up to the upper bounds"
