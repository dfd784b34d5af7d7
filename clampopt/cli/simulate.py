"""``clampopt simulate``: milling forces and the steady vibration of the workpiece along a pass."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import numpy as np
import typer

from clampopt.cli._common import (ConfigArg, ForcesOpt, NoPlotsOpt, OutOpt, fail, library_errors, load,
                                  parse_clamp_forces, registry_help, table, writing)
from clampopt.registry import CHATTER_METHODS, WORKPIECE_MODELS
from clampopt.runs._common import resolve_pass, workpiece_model
from clampopt.cli._progress import Progress, compile_notice
from clampopt.runs.simulate import SimulateRun, plot_comparison, run_simulate, simulate_stages


def lobe_accuracy_note(conv) -> str:
    """The lobe-accuracy note from the measured convergence (:func:`clampopt.checks.chatter.lobe_convergence`):
    doubling the intervals at the checked speeds, against ``LOBE_CONVERGENCE_RTOL``."""
    at = ", ".join(f"{s:.0f}" for s in conv.speeds_rpm)
    worst = float(np.max(conv.change))
    if conv.converged:
        return (f"lobes converged: {2 * conv.intervals} instead of {conv.intervals} intervals change the critical "
                f"depth by at most {100 * worst:.2g} % at {at} rpm")
    i = int(np.argmax(conv.change))
    return (f"lobes not converged below {conv.unresolved_below_rpm:.0f} rpm: {2 * conv.intervals} instead of "
            f"{conv.intervals} intervals change the critical depth by up to "
            f"{'more than 100' if not np.isfinite(worst) else f'{100 * worst:.2g}'} % (at {conv.speeds_rpm[i]:.0f} rpm; "
            f"checked {at} rpm): raise analysis.chatter_intervals for lobes there")


def simulate(config: Path = ConfigArg,
             pass_: List[str] = typer.Option(["first"], "--pass",
                                             help="first, last or a number; repeat to compare (first and last overlaid)"),
             clamp_forces: Optional[str] = ForcesOpt,
             time_domain: bool = typer.Option(False, "--time-domain",
                                              help="also integrate the whole pass in time, with regeneration"),
             lobes: bool = typer.Option(False, "--lobes", help="stability lobes (first, last and this pass)"),
             model: Optional[str] = typer.Option(None, "--model", help=registry_help(WORKPIECE_MODELS)),
             nonlinear: bool = typer.Option(False, "--nonlinear",
                                            help="also the nonlinear contact simulation at every sampled position"),
             quiet: bool = typer.Option(False, "--quiet", help="no progress on stderr"),
             output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """Milling forces and the steady vibration of the fixtured workpiece along a pass."""
    case = load(config)
    forces = parse_clamp_forces(clamp_forces, case)
    with library_errors():
        passes = [resolve_pass(case, p) for p in pass_]
        if output is not None and len(passes) > 1:
            fail("-o/--output takes one pass; with several --pass the files go to their default paths")
        workpiece_model(case, model)
    runs = []
    compile_notice(quiet)
    for k in passes:
        n_stages = simulate_stages(case, k, workpiece_model(case, model), time_domain, lobes, nonlinear)
        with library_errors(), Progress(n_stages, f"pass {k}: stage", quiet) as bar:
            run = run_simulate(case, k, forces, model, time_domain, lobes, nonlinear, progress=bar)
        path = Path(output or run.default_path())
        with writing(path):
            run.write(path)
            print_simulate(run)
            if not no_plots:
                run.plot(path, cutting_force=not runs)
        typer.echo(f"wrote {path}")
        runs.append(run)
    if not no_plots and len(runs) > 1:
        with writing(runs[-1].default_path().parent.parent):
            plot_comparison(runs)


def print_simulate(run: SimulateRun) -> None:
    case, s, resp, k = run.case, run.setup, run.response, run.pass_index
    if run.flexible is not None:
        fm = run.flexible
        typer.echo(f"flexible workpiece: {fm.work.n_dof} DOF, {len(fm.omega_rad_per_s)} modes "
                   f"({fm.modes.frequencies_hz[0]:.1f}-{fm.modes.frequencies_hz[-1]:.1f} Hz)")
    peak_f = run.peak_cutting_force_n
    typer.echo(f"pass {k}: {s.n_positions} tool positions, tooth frequency "
               f"{case.cutting.tooth_frequency_hz:.1f} Hz, peak cutting force on the workpiece "
               f"|F_x| {peak_f[0]:.0f} N, |F_y| {peak_f[1]:.0f} N, |F_z| {peak_f[2]:.0f} N")
    d = resp.contact_displacement_m
    static_dz = run.springs.static.normal_approach_m
    rows = [[name, f"{d[..., i, 2].max() * 1e6:.2f}", f"{d[..., i, 2].min() * 1e6:.2f}",
             f"{np.hypot(d[..., i, 0], d[..., i, 1]).max() * 1e6:.2f}", f"{static_dz[0, i] * 1e6:.2f}",
             f"{resp.contact_force_n[..., i, 2].min():.1f}"] for i, name in enumerate(case.fixture.names)]
    typer.echo(table(["contact", "max d_z (um)", "min d_z (um)", "max |d_t| (um)", "static delta_z (um)",
                      "min P, linear response (N)"], rows))
    typer.echo("min P, linear response: static preload plus the linear dynamic force (below 0: the linear model "
               "pulls on the contact, i.e. it has lifted off)")
    if run.time_domain is not None:
        td = run.time_domain
        peak, settled = run.time_domain_peaks_m()
        typer.echo(f"time domain: {len(td.time_s)} steps of {td.time_s[1] * 1e6:.1f} us over the pass; peak "
                   f"|d_z| {peak * 1e6:.2f} um ({settled * 1e6:.2f} um after 10 revolutions)")
    chat = run.chatter
    typer.echo(f"chatter ({CHATTER_METHODS.get(chat.method).label} '{chat.method}', "
               f"{chat.intervals_per_period} intervals per tooth period): spectral "
               f"radius {chat.max_spectral_radius:.4f} at {case.cutting.spindle_speed_rpm:g} rpm, "
               f"a_p {s.axial_depth_m * 1e3:g} mm: {'chatter-free' if chat.stable else 'CHATTERS'} "
               f"({', '.join(chat.kind)})")
    if run.lobes is not None:
        speeds = run.lobes.speeds_rpm
        lowest, at_rpm, at_op = run.lobes_summary_m()
        typer.echo(f"lobes of pass {k} over {speeds[0]:g}-{speeds[-1]:g} rpm: minimum critical depth "
                   f"{lowest * 1e3:.2f} mm at {at_rpm:.0f} rpm; at the operating speed {at_op * 1e3:.2f} mm "
                   f"(a_p {s.axial_depth_m * 1e3:g} mm)")
        typer.echo("  " + lobe_accuracy_note(run.lobes.convergence))
    if run.nonlinear is not None:
        print_nonlinear(case, run.nonlinear, s)


def print_nonlinear(case, nl, setup) -> None:
    """Per contact over the sampled positions: the lowest normal force after the entry
    transient and what the contact did (in contact, separates k times, lifted off for good),
    the slip path length per revolution (tangential sliding back and forth) and the net drift
    per revolution (creep: what the verdict limits); then the verdict in words at the position
    that fails hardest (the one ``nonlinear.png`` shows)."""
    rows = []
    for i, name in enumerate(case.fixture.names):
        p_min = nl.min_normal_force_n[:, i].min()
        events = int(nl.separation_events[:, i].sum())
        lifted = int(np.sum((nl.min_normal_force_n[:, i] <= 0) & (nl.separation_events[:, i] == 0)))
        state = ("in contact" if p_min > 0 else
                 ", ".join(t for t in (f"separates {events}x" if events else "",
                                       f"lifted off throughout at {lifted} positions" if lifted else "") if t))
        rows.append([name, f"{p_min:.1f}", state, f"{nl.slip_per_rev_m[:, i].max() * 1e6:.3f}",
                     f"{nl.contact_drift_per_rev_m[:, i].max() * 1e6:.3g}"])
    typer.echo(table(["contact", "min P after transient (N)", "contact state", "slip path per rev (um)",
                      "drift per rev (um)"], rows))
    from clampopt.runs.simulate import nonlinear_verdict_text

    typer.echo(f"nonlinear check at {len(nl.positions)} positions: {nonlinear_verdict_text(nl, setup)}")
