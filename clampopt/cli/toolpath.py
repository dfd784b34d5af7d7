"""``clampopt toolpath``: the passes and the in-process workpiece of a case's tool path, or the
stripe generator written as G-code."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from clampopt.cli._common import ConfigArg, NoPlotsOpt, OutOpt, PassOpt, library_errors, load, writing
from clampopt.io.atomic import atomic_path
from clampopt.runs.toolpath import export_gcode, run_toolpath

GcodeOpt = typer.Option(None, "--gcode", help="write the stripe generator's tool path as a G-code program to FILE "
                        "(and nothing else)", metavar="FILE")


def toolpath(config: Path = ConfigArg, pass_: str = PassOpt, gcode: Optional[Path] = GcodeOpt,
             output: Optional[Path] = OutOpt, no_plots: bool = NoPlotsOpt) -> None:
    """The tool path's passes and the in-process workpiece at a pass (toolpath.h5, toolpath.png);
    --gcode FILE: the stripe generator as a G-code program."""
    case = load(config)
    if gcode is not None:
        with library_errors():
            text = export_gcode(case)
        with writing(gcode):
            with atomic_path(gcode, suffix=".tmp") as tmp:
                tmp.write_text(text)
        typer.echo(f"wrote {gcode} ({case.tool_path.n_passes} passes)")
        return
    with library_errors():
        run = run_toolpath(case, pass_)
    path = output or run.default_path()
    with writing(path):
        run.write(path)
        if not no_plots:
            run.plot(path)
    s = run.samples
    eng = s.engagement
    cutting = [e for e in eng if not e.in_air]
    typer.echo(f"pass {run.pass_index} of {case.tool_path.n_passes} ({case.tool_path.description()}): "
               f"{s.n_positions} positions over {abs(s.path_m[-1] - s.path_m[0]) * 1e3:.0f} mm, {len(eng) - len(cutting)} in the air")
    if cutting:
        imm = np.degrees([e.immersion_rad for e in cutting])
        depth = np.array([e.axial_depth_m for e in cutting]) * 1e3
        typer.echo(f"immersion {imm.min():.1f}..{imm.max():.1f} deg, axial depth {depth.min():.2f}.."
                   f"{depth.max():.2f} mm; removed before the pass {run.removed_volume_m3[run.pass_index - 1] * 1e6:.1f}"
                   f" cm^3 of {case.workpiece.block.volume_m3 * 1e6:.0f}")
    typer.echo(f"wrote {path}")
