"""``clampopt report``: one self-contained HTML file of a study or a single pass, written from
the HDF5 result files alone."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from clampopt.cli._common import ConfigArg, fail, library_errors, load, writing
from clampopt.io import results
from clampopt.runs.optimize import parse_pass_range
from clampopt.runs.report import run_report


def report(config: Path = ConfigArg,
           pass_: Optional[str] = typer.Option(None, "--pass",
                                               help="passes to report: first, last, N, A-B or all "
                                                    "(default: every pass with results)"),
           output: Optional[Path] = typer.Option(None, "-o", "--output",
                                                 help="HTML file (default results/<stem>/report.html)")) -> None:
    """HTML report of a study (schedule, per-pass verdicts, modal sweep, chatter, nonlinear
    check, warnings) from its result files; CONFIG is the configuration or the study folder
    (results/<stem>), default output results/<stem>/report.html."""
    if config.is_dir():
        study, passes = config, None
        if pass_ is not None:
            fail("--pass needs the configuration (the pass numbering), not a folder")
    else:
        case = load(config)
        with library_errors():
            passes = parse_pass_range(case, pass_) if pass_ is not None else None
        study = results.study_dir(case)
    with library_errors():
        run = run_report(study, passes)
    path = Path(output or run.default_path())
    with writing(path):
        run.write(path)
    typer.echo(f"report of {len(run.sources)} result files: wrote {path}")
