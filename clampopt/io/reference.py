"""The configuration's field reference (docs/configuration.md), generated from the same
pydantic models as ``clampopt schema``'s JSON Schema: one table per section, every field
with its type, whether it is required or its default, and its description.
``python -m clampopt.io.reference > docs/configuration.md`` regenerates it; a test checks
that the file is current."""

from __future__ import annotations

import types
import typing

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from clampopt.io.schema import ConfigSpec

HEADER = """# Configuration reference

Generated from `clampopt/io/schema.py` by `python -m clampopt.io.reference > docs/configuration.md`
(the same models give `clampopt schema`, the JSON Schema for editors; a test checks this
file is current). Every field name carries its unit; unknown fields are errors.
`clampopt info CONFIG` lists the resolved value and origin (file or default) of every field
of a given configuration. The physical checks beyond types are in
[commands.md](commands.md#the-configuration).
"""


def _models(tp) -> list[type[BaseModel]]:
    """The pydantic models inside a type annotation (Optional, list, dict, Annotated)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    out = []
    for arg in typing.get_args(tp):
        out += _models(arg)
    return out


def _type_text(tp) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _type_text(typing.get_args(tp)[0])
    if origin is typing.Literal:
        return " \\| ".join(f"`{a}`" for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(_type_text(a) for a in args)
    if origin in (list, tuple):
        args = typing.get_args(tp)
        if origin is tuple and args and all(a is args[0] for a in args):
            return f"{len(args)} × {_type_text(args[0])}"
        return f"list of {_type_text(args[0])}" if args else "list"
    if origin is dict:
        return f"map of name → {_type_text(typing.get_args(tp)[1])}"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return "section"
    return getattr(tp, "__name__", str(tp))


def _default_text(field) -> str:
    if field.is_required():
        return "**required**"
    d = field.default
    if d is PydanticUndefined or isinstance(d, BaseModel):
        return "(section defaults)"
    if d is None:
        return "omitted"
    return '`""`' if d == "" else f"`{d}`"


_BOUNDS = (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤"), ("min_length", "length ≥"),
           ("max_length", "length ≤"))


def _bounds_text(field) -> str:
    """'> 0', '≥ 1, ≤ 16' from the field's constraints."""
    out = []
    for meta in field.metadata:
        for attr, sign in _BOUNDS:
            value = getattr(meta, attr, None)
            if value is not None:
                out.append(f"{sign} {value:g}" if isinstance(value, float) else f"{sign} {value}")
    return ", ".join(out)


def _section(model: type[BaseModel], path: str, seen: set) -> list[str]:
    lines = [f"## `{path}`", ""]
    doc = (model.__doc__ or "").strip().splitlines()
    if doc and not doc[0].startswith("!!!"):
        lines += [doc[0], ""]
    lines += ["| field | type | default | description |", "|---|---|---|---|"]
    subs = []
    for name, field in model.model_fields.items():
        desc = (field.description or "").replace("|", "\\|")
        bounds = _bounds_text(field)
        kind = _type_text(field.annotation) + (f" ({bounds})" if bounds else "")
        lines.append(f"| `{name}` | {kind} | {_default_text(field)} | {desc} |")
        for sub in _models(field.annotation):
            origin = typing.get_origin(field.annotation)
            suffix = "[]" if origin is list else (".<name>" if origin is dict else "")
            subs.append((sub, f"{path}.{name}{suffix}" if path != "(top level)" else f"{name}{suffix}"))
    out = lines + [""]
    for sub, sub_path in subs:
        key = (sub, sub_path)
        if key not in seen:
            seen.add(key)
            out += _section(sub, sub_path, seen)
    return out


def field_reference() -> str:
    """The Markdown field reference of :class:`~clampopt.io.schema.ConfigSpec`."""
    return HEADER + "\n" + "\n".join(_section(ConfigSpec, "(top level)", set()))


if __name__ == "__main__":
    print(field_reference(), end="")
