"""What every command shares: exit statuses, loading the configuration with clean errors,
the clamp-force option, option definitions, library errors as exit statuses, tables."""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn, Optional

import numpy as np
import typer

from clampopt.fe import FlexibleInputError
from clampopt.io.config import ConfigError, ConfigWarning, load_config
from clampopt.io.results import output_set
from clampopt.model.case import Case
from clampopt.model.statics import StaticInfeasibleError
from clampopt.runs._common import OptionError

EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 3
EXIT_INFEASIBLE = 4
EXIT_CANNOT_WRITE = 5
EXIT_MISSING_PASSES = 6  # schedule: some passes of the range have no result yet


def fail(message: str, code: int = EXIT_BAD_INPUT) -> NoReturn:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def load(config: Path, quiet: bool = False, uncertainty: Path | None = None) -> Case:
    """The configuration, or exit 2 with the loader's message (file, field, value, allowed);
    unusual values and unusual but usable process inputs are warnings on stderr, and (unless
    ``quiet``) a stripe tool path's idealisation a note after the command's output (:func:`clampopt.toolpath.stripes.stripe_idealisation`)."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConfigWarning)
            case = load_config(config, uncertainty)
    except ConfigError as exc:
        fail(str(exc))
    for w in caught:
        if issubclass(w.category, ConfigWarning):
            typer.echo(f"warning: {config}: {w.message}", err=True)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    from clampopt.io.consistency import process_warnings

    for message in process_warnings(case.spec):
        typer.echo(f"warning: {config}: {message}", err=True)
    if case.measured_sha256 and not quiet:  # measured FRFs: the fit's chatter cross-check at the cut
        from clampopt.frf.crosscheck import measured_warnings

        for message in measured_warnings(case):
            typer.echo(f"warning: {config}: spindle frf_file: {message}", err=True)
    if not quiet:
        from clampopt.toolpath.stripes import stripe_idealisation

        ideal = stripe_idealisation(case)
        if ideal is not None:
            NOTES.append(f"note: {ideal.note()}")
    return case


#: notes on stderr after a command's own output (:func:`flush_notes`, called by ``clampopt.cli.main``),
#: so that the warnings a command prints first stay first
NOTES: list[str] = []


def flush_notes() -> None:
    """Print and forget the notes of the command that ran (each once)."""
    for note in dict.fromkeys(NOTES):
        typer.echo(note, err=True)
    NOTES.clear()


@contextmanager
def writing(path):
    """The result file and plots of one run, all or none (:func:`clampopt.io.results.output_set`);
    an operating-system error is exit 5 naming the path and the reason."""
    try:
        with output_set():
            yield
    except OSError as exc:
        where = exc.filename or path
        reason = exc.strerror or str(exc)
        fail(f"cannot write results: {where}: {reason}. Nothing of this run was written: an earlier file "
             "there is intact and no temporary file is left", EXIT_CANNOT_WRITE)


@contextmanager
def library_errors():
    """Bad options (:class:`OptionError`) and inputs the FE workpiece cannot represent
    (:class:`FlexibleInputError`: a patch on no surface, a reduction that misses the
    excited frequencies, ...) exit 2; no static equilibrium exits 4."""
    try:
        yield
    except (OptionError, FlexibleInputError) as exc:
        fail(str(exc))
    except StaticInfeasibleError as exc:
        fail(str(exc), EXIT_INFEASIBLE)


def parse_clamp_forces(text: Optional[str], case: Case) -> Optional[np.ndarray]:
    """'F1,F2,...' in N -> array; ``None`` (the config's nominal forces) when not given."""
    if text is None:
        return None
    n = case.fixture.n_clamps
    try:
        values = np.array([float(v) for v in text.replace(" ", "").split(",") if v != ""])
    except ValueError:
        fail(f"--clamp-forces {text!r}: expected {n} comma-separated numbers in N, e.g. 6830,4330")
    if values.shape[0] != n or np.any(~np.isfinite(values)) or np.any(values <= 0):
        fail(f"--clamp-forces {text!r}: expected {n} positive forces in N "
             f"(clamps {', '.join(case.fixture.clamp_names)})")
    return values


def table(headers, rows) -> str:
    """Right-aligned columns under a header and a rule."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    line = "  ".join(h.rjust(w) for h, w in zip(headers, widths))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(out)


def named_forces(names, forces, fmt: str = ".0f") -> str:
    """'C1 6830 N, C2 4330 N'."""
    return ", ".join(f"{n} {v:{fmt}} N" for n, v in zip(names, forces))


def registry_help(registry, what: str = "default: config") -> str:
    """Help text of a registry-backed option: every name with its description."""
    return f"{registry.help()} ({what})"


ConfigArg = typer.Argument(..., exists=False, help="YAML configuration (see configs/pocket.yaml)")
PassOpt = typer.Option("first", "--pass", help="first, last or a pass number (1-based)")
ForcesOpt = typer.Option(None, "--clamp-forces", help="clamp forces in N, comma-separated (default: config)")
UncertaintyOpt = typer.Option(None, "--uncertainty", help="a YAML file of uncertain inputs (an uncertainty: "
                              "section, docs/robustness.md): it replaces the configuration's own, and the answer "
                              "is certified over it")
OutOpt = typer.Option(None, "-o", "--output", help="result file (default results/<stem>/pass-<k>/<command>.h5)")
NoPlotsOpt = typer.Option(False, "--no-plots", help="do not write plots")
