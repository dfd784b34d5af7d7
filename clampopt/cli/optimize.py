"""``clampopt optimize``: minimum clamping forces of a pass or of a range of passes
(exit 4 when nothing up to the bound ceiling is stable)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from clampopt.cli._common import (EXIT_INFEASIBLE, EXIT_UNSTABLE, ConfigArg, NoPlotsOpt, OutOpt, UncertaintyOpt, fail,
                                  library_errors, load,
                                  named_forces, registry_help, writing)
from clampopt.cli.simulate import print_nonlinear
from clampopt.cli.stability import CRITERION_HELP
from clampopt.checks.chatter.deciding import CHATTER_OFF_WARNING
from clampopt.io import results
from clampopt.registry import OPTIMIZERS
from clampopt.cli._progress import Progress, compile_notice
from clampopt.runs.optimize import (OptimizeRun, with_margins, max_yield_utilization, optimize_options, parse_pass_range,
                                    reuse_reason, run_optimize_passes, stored_answers)
from clampopt.runs._common import limiting_text, verdict_text
from clampopt.runs.schedule import ranges_text


def optimize(config: Path = ConfigArg,
             pass_: str = typer.Option("first", "--pass", help="first, last, N, a range A-B, or all"),
             method: Optional[str] = typer.Option(None, "--method", help=registry_help(OPTIMIZERS)),
             criterion: Optional[str] = typer.Option(None, "--criterion", help=CRITERION_HELP),
             seed: Optional[int] = typer.Option(None, "--seed", help="PSO seed (default: config)"),
             particles: Optional[int] = typer.Option(None, "--particles", min=2, help="PSO swarm size (default: config)"),
             max_iterations: Optional[int] = typer.Option(None, "--max-iterations", min=1,
                                                          help="PSO iterations at most (default: config)"),
             stall_iterations: Optional[int] = typer.Option(None, "--stall-iterations", min=1,
                                                            help="stop after this many iterations without "
                                                                 "improvement (default: config)"),
             tolerance: Optional[float] = typer.Option(None, "--tolerance", min=0.0,
                                                       help="relative improvement that counts (default: config)"),
             lower_bound_n: Optional[float] = typer.Option(None, "--lower-bound-n", min=0.0,
                                                           help="lower bound of every clamp force, N (default: config)"),
             upper_bound_n: Optional[float] = typer.Option(None, "--upper-bound-n", min=0.0,
                                                           help="initial upper bound of every clamp force, N; grows "
                                                                "while nothing is stable (default: config)"),
             upper_bound_ceiling_n: Optional[float] = typer.Option(None, "--upper-bound-ceiling-n", min=0.0,
                                                                   help="the upper bound grows up to this, N "
                                                                        "(default: config)"),
             grid_tolerance_n: Optional[float] = typer.Option(None, "--grid-tolerance-n", min=0.0,
                                                              help="grid method: refine until the step is below, N "
                                                                   "(default: config)"),
             global_search_every: Optional[int] = typer.Option(
                 None, "--global-search-every", min=1,
                 help="method rays: passes 1, 1+N, ... by the global search, the others continued from the previous "
                      "pass's answer (1: every pass global; default: config)"),
             verify: bool = typer.Option(False, "--verify",
                                         help="nonlinear contact check at every sampled position of the answer; "
                                              "exit 3 when it fails"),
             refine: Optional[str] = typer.Option(None, "--refine",
                                                  help="nonlinear: scale the optimum until the nonlinear check holds "
                                                       "and report that as the answer"),
             skip_existing: bool = typer.Option(False, "--skip-existing",
                                                help="reuse passes whose result exists and was computed from the same "
                                                     "inputs (configuration content, these options, result "
                                                     "schema); recompute the others and say why"),
             list_stale: bool = typer.Option(False, "--list-stale",
                                             help="compute nothing: print the passes of the range that "
                                                  "--skip-existing would compute (missing or computed from other "
                                                  "inputs), space-separated (the Snakemake workflow reads it)"),
             margins: bool = typer.Option(
                 True, "--margins/--no-margins",
                 help="the answer's margins: cutting-force growth, clamp-force drop and the sensitivity to each "
                      "input, for every pass (about 2 s a certified pass)"),
             uncertainty: Optional[Path] = UncertaintyOpt,
             quiet: bool = typer.Option(False, "--quiet", help="no progress on stderr"),
             output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Minimum clamping forces of a pass (exit 4 when nothing up to the bound ceiling is stable)."""
    case = load(config, quiet=quiet, uncertainty=uncertainty)
    with library_errors():
        passes = parse_pass_range(case, pass_)
        single = len(passes) == 1 and not _is_range(pass_)
        if output is not None and len(passes) > 1:
            fail("-o/--output takes one pass; with several passes the files go to their default paths")
        options = optimize_options(
            case, method, criterion, verify, refine, seed=seed, particles=particles, max_iterations=max_iterations,
            stall_iterations=stall_iterations, tolerance=tolerance, lower_bound_n=lower_bound_n,
            upper_bound_n=upper_bound_n, upper_bound_ceiling_n=upper_bound_ceiling_n,
            grid_tolerance_n=grid_tolerance_n, global_search_every=global_search_every)
    def path_of(k: int) -> Path:
        return Path(output or results.default_path(case, k, "optimize"))

    todo, reasons = passes, {}
    if list_stale:
        typer.echo(" ".join(str(k) for k in passes if reuse_reason(case, options, path_of(k)) is not None))
        return
    if skip_existing:
        reasons = {k: reuse_reason(case, options, path_of(k)) for k in passes}
        todo = [k for k in passes if reasons[k] is not None]
        report_reuse(passes, reasons)
    compile_notice(quiet)
    infeasible = rejected = False
    t_all = time.perf_counter()
    with library_errors(), Progress(len(todo), "pass", quiet, plain_notes=single) as bar:
        for run in run_optimize_passes(case, todo, options, bar.note, stored=stored_answers(case, options)):
            path = path_of(run.pass_index)
            if margins and run.result.stable:
                run = with_margins(run)
            with writing(path):
                run.write(path)
                if single:
                    print_optimum(run)
                    if not no_plots:
                        run.plot(path)
            bar.step(str(run.pass_index))
            if single:
                typer.echo(f"wrote {path}")
            else:
                print_pass_line(run)
            if run.result.stable and run.rejected_by_nonlinear_check:
                rejected = True
                typer.echo(f"pass {run.pass_index}: the nonlinear contact check REJECTS the answer (fails at "
                           f"{int((~run.check.stable_at).sum())} of {len(run.check.stable_at)} sampled positions): "
                           f"do not cut with these forces; use --criterion nonlinear or --refine nonlinear", err=True)
            if not run.result.stable:
                infeasible = True
                typer.echo(f"pass {run.pass_index}: {run.result.message}", err=True)
    reused = [k for k in passes if k not in todo]
    infeasible = infeasible or any(not _stable_on_file(path_of(k)) for k in reused)
    for k in (k for k in reused if _rejected_on_file(path_of(k))):
        rejected = True
        typer.echo(f"pass {k} (reused): the nonlinear contact check REJECTED this answer: do not cut with these "
                   "forces; use --criterion nonlinear or --refine nonlinear", err=True)
    if not single:
        typer.echo(f"{len(passes)} passes ({len(todo)} computed) in {time.perf_counter() - t_all:.1f} s")
    if infeasible:
        raise typer.Exit(EXIT_INFEASIBLE)
    if rejected:
        raise typer.Exit(EXIT_UNSTABLE)


def _is_range(text: str) -> bool:
    t = text.strip().lower()
    return t == "all" or ("-" in t and not t.startswith("-"))


def report_reuse(passes: list[int], reasons: dict) -> None:
    """How many passes are reused and how many recomputed, and why (``--skip-existing``)."""
    reused = [k for k in passes if reasons[k] is None]
    why: dict[str, list[int]] = {}
    for k in passes:
        if reasons[k] is not None:
            why.setdefault(reasons[k], []).append(k)
    parts = [f"{what}: pass {ranges_text(ks)}" for what, ks in why.items()]
    typer.echo(f"reusing {len(reused)} of {len(passes)} passes (input digest matches); recomputing "
               f"{len(passes) - len(reused)}" + (f" ({'; '.join(parts)})" if parts else ""))


def _stable_on_file(path: Path) -> bool:
    """The stable flag of a reused pass result."""
    return bool(results.read_pass_summary(path)["stable"])


def _rejected_on_file(path: Path) -> bool:
    """A reused pass result whose answer the nonlinear check rejected (``--verify``)."""
    import h5py

    with h5py.File(path, "r") as f:
        return "optimize/verify/stable" in f and bool(f["optimize/stable"][()]) and not bool(
            f["optimize/verify/stable"][()])


def print_optimum(run: OptimizeRun) -> None:
    """The answer of a single-pass run, its margins, and what it was checked against."""
    case, res, o, k = run.case, run.result, run.options, run.pass_index
    m, names = res.margins, case.fixture.clamp_names
    typer.echo(f"pass {k}: {res.method} ({o.criterion} criterion): {named_forces(names, res.clamp_forces_n)}, "
               f"|F| {res.norm_n:.1f} N, {'stable' if res.stable else 'NOT stable'}")
    if run.linear is not None:
        lin = run.linear
        typer.echo(f"fast-criterion optimum ({lin.method}, {lin.criterion}): {named_forces(names, lin.clamp_forces_n)}, "
                   f"|F| {lin.norm_n:.1f} N{'' if lin.stable else ' (NOT stable)'} — not the answer")
    if run.certified is not None:
        c = run.certified
        below = (f"; {c.below_scale:g} x the answer fails at position {c.below_fails_at}"
                 if c.below_fails_at >= 0 else "")
        if run.check is not None and len(run.check.positions) < run.setup.n_positions:  # chatter decided first
            typer.echo(f"not certified: the cut chatters at {len(run.check.positions)} of {run.setup.n_positions} "
                       f"sampled positions (integrated there only); {c.simulations} integrations, {c.wall_time_s:.1f} s")
        elif run.check is not None:
            word = "certified" if run.result.stable else "not certified"
            typer.echo(f"{word}: the nonlinear contact check holds at {int(run.check.stable_at.sum())} of "
                       f"{len(run.check.stable_at)} sampled positions{below}; {c.simulations} integrations, "
                       f"{c.wall_time_s:.1f} s")
    if run.robust is not None:
        r = run.robust
        word = "holds over" if r.verified and res.stable else "does NOT hold over"
        typer.echo(f"uncertainty: the answer {word} the set ({len(r.scenarios)} scenarios certified, "
                   f"{r.tried} ranked, {r.checked} checked in {r.rounds} rounds); worst case "
                   f"{r.worst.describe()} (score {r.worst_score:.3f}); actuators at F (1 - accuracy)")
    if run.answer_margins is not None:
        for line in run.answer_margins.lines():
            typer.echo(line)
    if not case.analysis.chatter_decides:
        typer.secho(f"warning: {CHATTER_OFF_WARNING}", err=True, fg="yellow")
    if m.chatter_stable is not None:
        lim = run.chatter_limit
        ratio = "" if lim is None or not lim.max_depth_m < float("inf") else (
            f"; chatter-free up to a_p {lim.max_depth_m * 1e3:.2f} mm at {lim.spindle_speed_rpm:g} rpm "
            f"(a_p/a_lim {lim.depth_ratio:.2f})")
        typer.echo(f"chatter at the answer: spectral radius {m.chatter_spectral_radius:.4f} "
                   f"({'chatter-free' if m.chatter_stable else 'CHATTERS'}, margin {1 - m.chatter_spectral_radius:.3f})"
                   + ratio)
    typer.echo(f"verdict at the answer: {verdict_text(m)}; restraint load factor {m.restraint_load_factor:.3f}; max yield utilisation "
               f"{max_yield_utilization(run):.1f} (P_y {case.fixture.laws.yield_force_n.min():.0f} N)")
    typer.echo(f"{res.evaluations} evaluations, {res.wall_time_s:.2f} s; upper bound {res.upper_bound_n:.0f} N")
    if run.check is not None and run.certified is None and run.refined is None:
        typer.echo("verify (nonlinear contacts at every sampled position of the answer):")
        print_nonlinear(case, run.check, run.setup)
    if run.refined is not None:
        r = run.refined
        typer.echo(f"refine nonlinear: scale {r.scale:.3f} on the fast optimum -> "
                   f"{named_forces(names, r.clamp_forces_n)}"
                   f" ({'holds at every sampled position' if r.stable else 'NOT reached below the ceiling'};"
                   f" {r.simulations} nonlinear pass checks): the answer")


def print_pass_line(run: OptimizeRun) -> None:
    """One line per pass of a multi-pass run."""
    res, m = run.result, run.result.margins
    typer.echo(f"pass {run.pass_index:3d}: {named_forces(run.case.fixture.clamp_names, res.clamp_forces_n)}  "
               f"|F| {res.norm_n:8.1f} N  {'stable' if res.stable else 'NOT stable'}  limiting: "
               f"{limiting_text(m.limiting_check, m.limiting_contact)}  {res.evaluations} evals {res.wall_time_s:.1f} s")
