"""Command-line interface: a thin layer over :mod:`clampopt.runs` (``main(argv)`` for tests).

Each command is one module (``info``, ``static``, ``modal``, ``simulate``, ``stability``,
``optimize``, ``schedule``, ``report``, ``toolpath``, ``schema``, ``fit-frf``, ``fit-coefficients``) that parses its options, calls its one library function, prints the summary,
writes the result file and the plots, and sets the exit status; what they share is in
``_common``.

Exit status: 0 success, 2 bad input (configuration or options), 3 unstable (stability),
4 infeasible (no clamp forces or no static equilibrium), 5 cannot write results (the path and
the operating system's reason; nothing of the run written, the earlier files intact), 6 missing
passes (``schedule``: a pass of the range has no result yet; the message gives the command).
"""

from __future__ import annotations

import sys

import typer

from clampopt.cli._common import (EXIT_BAD_INPUT, EXIT_CANNOT_WRITE, EXIT_INFEASIBLE,  # noqa: F401 (re-exported)
                                  EXIT_MISSING_PASSES, EXIT_UNSTABLE, flush_notes)
from clampopt.cli.fit_coefficients import fit_coefficients
from clampopt.cli.fit_frf import fit_frf
from clampopt.cli.info import info
from clampopt.cli.modal import modal
from clampopt.cli.optimize import optimize
from clampopt.cli.report import report
from clampopt.cli.schedule import schedule
from clampopt.cli.schema import schema
from clampopt.cli.simulate import simulate
from clampopt.cli.stability import stability
from clampopt.cli.static import static
from clampopt.cli.toolpath import toolpath

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Minimum clamping forces for a fixtured workpiece under milling vibration.")


def _version(value: bool) -> None:
    if value:
        from clampopt import __version__

        typer.echo(f"clampopt {__version__}")
        raise typer.Exit(0)


@app.callback()
def _group(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                        help="print the version and exit")) -> None:
    """Minimum clamping forces for a fixtured workpiece under milling vibration."""


for _command in (info, static, modal, simulate, stability, optimize, schedule, report, toolpath, schema):
    app.command()(_command)
app.command("fit-frf")(fit_frf)
app.command("fit-coefficients")(fit_coefficients)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit status.
    Usage errors (unknown option, missing argument) exit with status 2, as bad input."""
    try:
        app(args=argv, prog_name="clampopt", standalone_mode=True)
    except SystemExit as exc:
        return int(exc.code or 0) if not isinstance(exc.code, str) else 1
    finally:
        flush_notes()
    return 0


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
