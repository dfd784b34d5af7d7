"""The command-line reference (docs/cli.md), generated from the Typer app itself: every
command with its help text, its usage line and a table of its arguments and options (type,
default, help). ``python -m clampopt.cli.reference > docs/cli.md`` regenerates it; a test
checks that the file is current (as for docs/configuration.md, :mod:`clampopt.io.reference`)."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import typer

HEADER = """# Command-line reference

Generated from the Typer app (`clampopt/cli/`) by `python -m clampopt.cli.reference > docs/cli.md`;
a test checks this file is current. What the commands compute and write, the exit statuses
and the configuration are explained in [commands.md](commands.md); the configuration's fields
in [configuration.md](configuration.md).

Exit status of every command: 0 success, 2 bad input (the message names the field or option;
no traceback), 3 unstable (`stability`, `optimize --verify`), 4 infeasible, 5 cannot write
results, 6 missing passes (`schedule`).
"""

_TYPE_NAMES = {Path: "PATH", str: "TEXT", int: "INTEGER", float: "FLOAT", bool: "BOOLEAN"}


def _cell(text) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _type(param) -> str:
    if getattr(param, "is_flag", False):
        return "flag"
    ann = param.type_descriptor.annotation
    for arg in (ann, *getattr(ann, "__args__", ())):
        if arg in _TYPE_NAMES:
            return _TYPE_NAMES[arg] + (", repeatable" if param.multiple else "")
    return getattr(ann, "__name__", str(ann))


def _default(param) -> str:
    if param.required:
        return "required"
    d = param.default
    if d is None or (getattr(param, "is_flag", False) and d is False and not param.secondary_opts):
        return ""
    if isinstance(d, bool) and param.secondary_opts:
        return param.opts[0] if d else param.secondary_opts[0]
    return f"`{d}`"


def _names(param) -> str:
    if type(param).__name__ == "TyperArgument":
        return f"`{param.name.upper()}`"
    return " / ".join(f"`{o}`" for o in (*param.opts, *param.secondary_opts))


def _first_sentence(text) -> str:
    return re.split(r"\.(?:\s|$)", inspect.cleandoc(text or ""), maxsplit=1)[0]


def cli_reference() -> str:
    """The Markdown reference of every command of :data:`clampopt.cli.app`."""
    from clampopt.cli import app

    group = typer.main.get_command(app)
    lines = [HEADER, "| command | what it does |", "|---|---|"]
    commands = [group.commands[n] for n in group.commands]
    for c in commands:
        lines.append(f"| [`{c.name}`](#clampopt-{c.name}) | {_cell(_first_sentence(c.help))} |")
    lines.append("")
    for c in commands:
        args = " ".join(p.name.upper() if not p.multiple else f"{p.name.upper()}..."
                        for p in c.params if type(p).__name__ == "TyperArgument")
        lines += [f"## clampopt {c.name}", "", inspect.cleandoc(c.help or ""), "",
                  f"Usage: `clampopt {c.name} [OPTIONS] {args}`".rstrip("` ") + "`", "",
                  "| argument / option | type | default | help |", "|---|---|---|---|"]
        for p in c.params:
            if p.hidden:
                continue
            lines.append(f"| {_names(p)} | {_type(p)} | {_default(p)} | {_cell(p.help or '')} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(cli_reference(), end="")
