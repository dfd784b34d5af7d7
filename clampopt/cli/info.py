"""``clampopt info``: what a configuration describes and every setting's resolved value and
origin (exit 2 on a bad configuration, like every command). ``--passes`` prints the pass
count only (the Makefile and the Snakemake workflow read it)."""

from __future__ import annotations

from pathlib import Path

import typer

from clampopt.cli._common import ConfigArg, load, table
from clampopt.runs.info import run_info


def info(config: Path = ConfigArg,
         passes: bool = typer.Option(False, "--passes", help="print the number of passes only"),
         settings: bool = typer.Option(True, "--settings/--no-settings",
                                       help="list every setting with its value and origin (file or default)")) -> None:
    """Passes, levels, removed fraction, mass at the first and last pass, contacts with their
    elements, and every setting's resolved value and origin. Computes nothing, writes nothing."""
    run = run_info(load(config, quiet=passes))
    if passes:
        typer.echo(str(run.n_passes))
        return
    case = run.case
    typer.echo(f"{config}: {case.spec.name or case.stem}")
    for line in run.tool_path_lines():
        typer.echo(line)
    typer.echo(f"workpiece model: {case.workpiece_model}; criterion: {case.analysis.criterion}; "
               f"optimizer: {case.optimizer.method}")
    typer.echo("contacts:")
    typer.echo(table(("name", "kind", "element", "position_mm", "friction"), run.contact_rows()))
    if settings:
        typer.echo("settings:")
        rows = run.settings()
        width = max(len(s.path) for s in rows)
        for s in rows:
            note = f"  ({s.note})" if s.note else ""
            typer.echo(f"  {s.path:<{width}}  {s.origin:<7}  {_text(s.value)}{note}")


def _text(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return "null" if value is None else str(value)
