"""Loading a configuration: YAML text -> schema (:mod:`clampopt.io.schema`) -> physical checks
(:mod:`clampopt.io.validate`) -> the SI :class:`~clampopt.model.case.Case`
(:mod:`clampopt.io.build`). Every problem is reported as one :class:`ConfigError` naming the
field paths.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from pydantic import ValidationError

from clampopt.io import build
from clampopt.io.plausible import ConfigWarning, plausibility, work_issues  # noqa: F401  (re-exported)
from clampopt.io.safe_yaml import check_finite, check_strings, load_yaml, read_text
from clampopt.io.schema import ConfigSpec, OptimizerSpec  # noqa: F401  (re-exported)
from clampopt.io.validate import ConfigError, ConfigIssue, from_validation_error, physical_issues
from clampopt.model.case import Case

__all__ = ["ConfigError", "ConfigIssue", "ConfigSpec", "ConfigWarning", "OptimizerSpec", "build_case", "load_config",
           "modified", "parse_config", "physical_issues"]


def build_case(cfg: ConfigSpec, text: str, source: str = "<config>") -> Case:
    """Check the physics of a parsed spec and convert it to SI (raises :class:`ConfigError`;
    unusual values are issued as :class:`ConfigWarning`)."""
    issues = work_issues(cfg)  # input size first: the other checks loop over the contacts
    if not issues:
        issues = physical_issues(cfg) + plausibility(cfg)
    if issues:
        raise ConfigError(source, issues)
    if cfg.gcode is None:
        return _with_measured(cfg, text, source)
    from clampopt.toolpath.gcode import GcodeError

    program = str(build.gcode_program_path(cfg, source))
    try:
        case = _with_measured(cfg, text, source)
    except GcodeError as exc:
        raise ConfigError(source, [ConfigIssue("gcode.program", program, str(exc))]) from None
    except OSError as exc:
        raise ConfigError(source, [ConfigIssue("gcode.program", program,
                                               f"cannot read the program: {exc.strerror or exc}")]) from None
    issues = program_work_issues(case) + program_contact_issues(cfg, case)
    if issues:
        raise ConfigError(source, issues)
    return case


def _with_measured(cfg: ConfigSpec, text: str, source: str) -> Case:
    """:func:`build.build_case`, a measured FRF that gives no fit a :class:`ConfigError` naming
    its ``spindle.<axis>.frf_file``."""
    from clampopt.frf.data import FrfInputError

    try:
        return build.build_case(cfg, text, source)
    except FrfInputError as exc:
        field = getattr(exc, "field", "spindle")
        axis = field.split(".")[1] if field.count(".") == 2 else None
        value = getattr(cfg.spindle, axis).frf_file if axis else None
        raise ConfigError(source, [ConfigIssue(field, value, str(exc))]) from None


def program_work_issues(case: Case) -> list[ConfigIssue]:
    """The per-pass sample count of a G-code program's longest pass over
    :data:`clampopt.io.plausible.MAX_SAMPLES_PER_PASS` (known once the program is read)."""
    from clampopt.io.plausible import MAX_SAMPLES_PER_PASS
    from clampopt.toolpath.passes import pass_length_m

    tp, spacing = case.tool_path, case.analysis.sample_spacing_m
    longest = max(pass_length_m(tp, k) for k in range(1, tp.n_passes + 1))
    n_pos = max(2, int(np.ceil(longest / spacing - 1e-9)) + 1)
    if n_pos <= MAX_SAMPLES_PER_PASS:
        return []
    return [ConfigIssue("analysis.sample_spacing_mm", spacing * 1e3,
                        f"the program's longest pass ({longest * 1e3:.0f} mm) sampled at it has {n_pos:,} positions, "
                        f"over the limit {MAX_SAMPLES_PER_PASS:,} (MAX_SAMPLES_PER_PASS); use a spacing of at least "
                        f"{longest * 1e3 / (MAX_SAMPLES_PER_PASS - 1):.3g} mm or gcode.passes: moves")]


def program_contact_issues(cfg, case: Case) -> list[ConfigIssue]:
    """Contacts on material the program removes (known once it is read; the stripe
    generator's pocket is checked with the configuration): the solid just inside the contact
    point, along its inward normal, must be left in the finished part's Z-map."""
    finished = case.tool_path.removed_before(case.tool_path.n_passes + 1)
    index = {c.name: i for i, c in enumerate(cfg.fixture.contacts)}
    issues = []
    for name, p, n in zip(case.fixture.names, case.fixture.positions_m, case.fixture.normals):
        probe = p + np.asarray(n) * 1e-4
        height = finished.height_at_m(probe[:2])
        if probe[2] >= height:
            i = index[name]
            issues.append(ConfigIssue(
                f"fixture.contacts[{i}].position_mm", list(cfg.fixture.contacts[i].position_mm),
                f"lies on material the program removes (the program cuts the material under it down to "
                f"z = {height * 1e3:.2f} mm): the element would lose its support; place it on material the "
                "program leaves"))
    return issues


def _validate(data: dict, source: str) -> ConfigSpec:
    try:
        return ConfigSpec.model_validate(data)
    except ValidationError as err:
        raise from_validation_error(source, err) from None


def parse_config(text: str, source: str = "<config>", uncertainty: str | Path | None = None) -> Case:
    """Parse YAML text into a :class:`Case` (raises :class:`ConfigError`). ``uncertainty``: a
    file whose ``uncertainty`` section (or whole mapping) replaces the configuration's; its
    text joins the configuration's (so the digest of every result covers it)."""
    data = load_yaml(text, source)  # bounded: size, depth, aliases; duplicate keys refused
    if uncertainty is not None and isinstance(data, dict):
        section, extra = uncertainty_section(uncertainty)
        data["uncertainty"] = section
        text = text + extra
    if not isinstance(data, dict):
        raise ConfigError(source, [ConfigIssue("(top level)", type(data).__name__, "must be a mapping of sections")])
    issues = check_strings(data) + check_finite(data) + boolean_issues(data)
    if issues:
        raise ConfigError(source, issues)
    return build_case(_validate(data, source), text, source)


#: the only fields that take true/false; YAML booleans anywhere else are refused (pydantic
#: would read ``flutes: true`` as 1)
BOOLEAN_FIELDS = ("gravity", "tool.helix_model")


def boolean_issues(data, path: str = "") -> list[ConfigIssue]:
    """Booleans given where a number or a name is expected."""
    issues = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        p = f"{path}[{key}]" if isinstance(key, int) else (f"{path}.{key}" if path else str(key))
        if isinstance(value, bool) and p not in BOOLEAN_FIELDS:
            issues.append(ConfigIssue(p, value, "a boolean (true/false, yes/no, on/off) is not allowed here: "
                                      "give a number or a name"))
        elif isinstance(value, (dict, list)):
            issues += boolean_issues(value, p)
    return issues


def uncertainty_section(path: str | Path) -> tuple[dict, str]:
    """The uncertainty set of an ``--uncertainty`` file (its ``uncertainty`` section, or the
    whole mapping), validated with the file named in any error, and the text it adds to the
    configuration's (commented, so the configuration's own text stays what it was)."""
    from clampopt.io.schema import UncertaintySpec

    p = Path(path)
    text = read_text(p)
    data = load_yaml(text, str(p))
    if isinstance(data, dict) and set(data) == {"uncertainty"}:
        data = data["uncertainty"]
    if not isinstance(data, dict):
        raise ConfigError(str(p), [ConfigIssue("(top level)", type(data).__name__,
                                               "must be a mapping of uncertain inputs (or an uncertainty: section)")])
    issues = check_strings(data) + check_finite(data) + boolean_issues(data)
    if issues:
        raise ConfigError(str(p), issues)
    try:
        UncertaintySpec.model_validate(data)
    except ValidationError as err:
        raise from_validation_error(str(p), err) from None
    extra = f"\n# --uncertainty {p.name}:\n" + "".join(f"# {line}\n" for line in text.splitlines())
    return data, extra


def load_config(path: str | Path, uncertainty: str | Path | None = None) -> Case:
    """Read and validate a configuration file (UTF-8, or UTF-16 with a byte-order mark; at most
    :data:`clampopt.io.safe_yaml.MAX_FILE_BYTES`); ``uncertainty``: see :func:`parse_config`."""
    p = Path(path)
    return parse_config(read_text(p), str(p), uncertainty)


def modified(case: Case, updates: dict) -> Case:
    """A case with some spec fields replaced (nested dict of sections, schema units),
    re-validated and converted again."""
    data = case.spec.model_dump()

    def merge(base, upd):
        for key, value in upd.items():
            if isinstance(value, dict) and isinstance(base.get(key), dict):
                merge(base[key], value)
            else:
                base[key] = value

    merge(data, updates)
    spec = _validate(data, case.source)
    text = case.text + "\n# modified in code: " + yaml.safe_dump(updates, default_flow_style=True)
    return build_case(spec, text, case.source)
