"""``info``: what a configuration describes, without computing anything: the tool path
(passes, levels, stripes, removed fraction, mass at the first and last pass), the contacts
with their elements, and every setting's resolved value with its origin (the file or the
schema's default)."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel

from clampopt.model.case import Case


@dataclass(frozen=True)
class Setting:
    """One leaf of the configuration: its dotted path, the resolved value, 'file' or 'default'."""

    path: str
    value: object
    origin: str
    note: str = ""  # the field's description when the value is omitted (what stands in for it)


def settings(spec: BaseModel, prefix: str = "", from_file: bool = True) -> list[Setting]:
    """Every leaf field of ``spec`` (nested models, lists and dicts of models walked), in
    schema order; ``origin`` is 'file' for fields the file sets and 'default' otherwise."""
    out: list[Setting] = []
    for name in type(spec).model_fields:
        value = getattr(spec, name)
        path = f"{prefix}{name}"
        set_here = from_file and name in spec.model_fields_set
        if isinstance(value, BaseModel):
            out += settings(value, path + ".", set_here)
        elif isinstance(value, list) and value and isinstance(value[0], BaseModel):
            for i, item in enumerate(value):
                out += settings(item, f"{path}[{i}].", set_here)
        elif isinstance(value, dict) and value and isinstance(next(iter(value.values())), BaseModel):
            for key, item in value.items():
                out += settings(item, f"{path}.{key}.", set_here)
        else:
            note = (type(spec).model_fields[name].description or "") if value is None else ""
            out.append(Setting(path, value, "file" if set_here else "default", note))
    return out


@dataclass(frozen=True)
class InfoRun:
    """The summary of a case (no result file: ``info`` writes nothing)."""

    case: Case

    @property
    def n_passes(self) -> int:
        return self.case.tool_path.n_passes

    def tool_path_lines(self) -> list[str]:
        tp, wp = self.case.tool_path, self.case.workpiece
        first, last = wp.at_pass(1), wp.at_pass(tp.n_passes)
        done = wp.after_all_passes()
        return [f"passes: {tp.n_passes} ({tp.description()})",
                f"removed volume fraction after the last pass: {done.removed_volume_fraction:.4f}",
                f"mass at the start of pass 1: {first.mass_kg:.3f} kg; at the start of pass {tp.n_passes}: "
                f"{last.mass_kg:.3f} kg; finished part: {done.mass_kg:.3f} kg"]

    def contact_rows(self) -> list[tuple[str, ...]]:
        """(name, kind, element, position mm, friction) in the file's order."""
        spec = self.case.spec.fixture
        rows = []
        for c in spec.contacts:
            mu = c.friction_coefficient if c.friction_coefficient is not None else spec.friction_coefficient
            el = spec.elements[c.element]
            rows.append((c.name, c.kind, f"{c.element} ({element_text(el)}){actuator_text(c)}",
                         "(" + ", ".join(f"{v:g}" for v in c.position_mm) + ")", f"{mu:g}"))
        return rows

    def settings(self) -> list[Setting]:
        return settings(self.case.spec)


FIELD_WORDS = {"tip_radius_mm": "tip R {} mm", "pad_radius_mm": "pad a {} mm", "body_radius_mm": "body R {} mm",
               "length_mm": "L {} mm", "normal_stiffness_n_per_m": "k_n {} N/m",
               "tangential_stiffness_n_per_m": "k_t {} N/m", "rated_load_n": "rated {} N"}


def element_text(el) -> str:
    """'spherical-tip: tip R 19.8 mm, body R 20 mm, L 30 mm': an element by its law's fields."""
    fields = el.law_fields()
    return f"{el.law}: " + ", ".join(FIELD_WORDS.get(k, k + " {}").format(f"{v:g}") for k, v in fields.items())


def actuator_text(c) -> str:
    """', actuator 2455-17181 N, piston 490.9 mm2' for a clamp with an actuator range."""
    if c.kind != "clamp" or (c.min_force_n is None and c.max_force_n is None):
        return ""
    lo = f"{c.min_force_n:g}" if c.min_force_n is not None else "lower_bound_n"
    hi = f"{c.max_force_n:g}" if c.max_force_n is not None else "ceiling"
    return f", actuator {lo}-{hi} N" + (f", piston {c.piston_area_mm2:g} mm2" if c.piston_area_mm2 else "")


def run_info(case: Case) -> InfoRun:
    return InfoRun(case)
