"""The hostile-input corpus: bad, hostile and unusual inputs, each with the exit status it must
end in and a text its message must contain (the field, option or limit it names).

A case is one of
* ``edit(path, value)``: the pocket example with one field set (``DELETE`` removes it),
* ``text(old, new)``: the example's YAML text with a substitution (duplicate keys, YAML 1.1
  booleans, aliases),
* ``raw(bytes)``: a whole file (encodings, binary, bombs),
and optional CLI arguments (``{config}`` and ``{out}`` are filled in; default
``static {config} --no-plots -o {out}``).

Classes: nonfinite, range (impossible, the unit named), unusual (warning, exit 0), boolean,
duplicate, geometry, encoding, syntax, size (input limits), work (derived-work limits),
strings, schema, cli, io.
"""

from __future__ import annotations

import codecs
import random
import re
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
POCKET_TEXT = (ROOT / "configs" / "pocket.yaml").read_text(encoding="utf-8")
DELETE = object()
STATIC = ("static", "{config}", "--no-plots", "-o", "{out}")
INF, NAN = float("inf"), float("nan")


@dataclass(frozen=True)
class Case:
    id: str
    cls: str
    exit: int
    names: str  # text the stderr message must contain
    edits: tuple = ()  # (path, value) on the parsed example
    subs: tuple = ()  # (old, new) on the example's text
    data: bytes | None = None  # the whole file
    argv: tuple = STATIC
    extra: dict = field(default_factory=dict)


def edit(id, cls, path, value, exit=2, names=None, argv=STATIC, **more):
    edits = ((path, value),) + tuple(more.pop("and_", ()))
    return Case(id, cls, exit, names or path, edits=edits, argv=argv)


def text(id, cls, old, new, exit=2, names="", argv=STATIC, count=1):
    return Case(id, cls, exit, names, subs=((old, new, count),), argv=argv)


def raw(id, cls, data: bytes, exit=2, names="(file)", argv=STATIC):
    return Case(id, cls, exit, names, data=data, argv=argv)


def cli(id, args, exit=2, names="", cls="cli"):
    return Case(id, cls, exit, names, argv=tuple(args))


def _bomb(levels=9, fan=9) -> bytes:
    lines = ['a0: &a0 ["lol"]']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * fan) + "]")
    return ("\n".join(lines) + "\n").encode()


def _contacts(n: int) -> list[dict]:
    return [{"name": f"X{i}", "kind": "locator", "position_mm": [0, 0, -150], "element": "standard"}
            for i in range(n)]


CASES: list[Case] = [
    # --- non-finite numbers: the field is named ---
    edit("nan-density", "nonfinite", "workpiece.material.density_kg_per_m3", INF),
    edit("nan-modulus", "nonfinite", "workpiece.material.youngs_modulus_gpa", NAN),
    edit("inf-friction", "nonfinite", "fixture.friction_coefficient", INF),
    edit("nan-clamp", "nonfinite", "fixture.clamp_forces_n[0]", NAN),
    edit("neginf-clamp", "nonfinite", "fixture.clamp_forces_n[1]", -INF),
    edit("nan-kw", "nonfinite", "fixture.contacts[0].workpiece_stiffness_n_per_m", NAN),
    edit("nan-runout", "nonfinite", "tool.runout_mm", [NAN, 0.0, 0.0, 0.0], names="tool.runout_mm[0]"),
    edit("inf-speed", "nonfinite", "cutting.spindle_speed_rpm", INF),
    edit("inf-spindle-k", "nonfinite", "spindle.x.stiffness_n_per_m", INF),
    edit("nan-block", "nonfinite", "workpiece.block.lower_mm[0]", NAN),
    edit("inf-pocket", "nonfinite", "tool_path.pocket.upper_mm[2]", INF),
    edit("nan-alpha", "nonfinite", "fixture_damping.rayleigh_alpha_per_s", NAN),
    edit("inf-ceiling", "nonfinite", "optimizer.upper_bound_ceiling_n", INF),
    edit("nan-spacing", "nonfinite", "analysis.sample_spacing_mm", NAN),
    edit("nan-string-density", "nonfinite", "workpiece.material.density_kg_per_m3", "nan"),
    edit("inf-string-feed", "nonfinite", "cutting.feed_rate_mm_per_s", "inf"),
    edit("nan-position", "nonfinite", "fixture.contacts[3].position_mm[2]", NAN),
    edit("inf-tip", "nonfinite", "fixture.elements.standard.tip_radius_mm", INF),
    # --- impossible values: the unit and, for a unit slip, the unit meant ---
    edit("modulus-mpa", "range", "workpiece.material.youngs_modulus_gpa", 70300, names="did you give MPa?"),
    edit("modulus-pa", "range", "workpiece.material.youngs_modulus_gpa", 7.03e10, names="did you give Pa?"),
    edit("fixture-modulus-mpa", "range", "fixture.material.youngs_modulus_gpa", 201000,
         names="fixture.material.youngs_modulus_gpa"),
    edit("density-gcc", "range", "workpiece.material.density_kg_per_m3", 2.7, names="did you give g/cm³?"),
    edit("yield-pa", "range", "workpiece.material.yield_strength_mpa", 5e8, names="did you give Pa?"),
    edit("kw-zero", "range", "fixture.contacts[0].workpiece_stiffness_n_per_m", 0,
         names="fixture.contacts[0].workpiece_stiffness_n_per_m"),
    edit("kw-negative", "range", "fixture.contacts[2].workpiece_stiffness_n_per_m", -5.9e7,
         names="fixture.contacts[2].workpiece_stiffness_n_per_m"),
    edit("kw-vector-zero", "range", "fixture.contacts[1].workpiece_stiffness_n_per_m", [5.9e7, 0, 5.9e7],
         names="fixture.contacts[1].workpiece_stiffness_n_per_m[1]"),
    edit("spindle-k-huge", "range", "spindle.x.stiffness_n_per_m", 1e15),
    edit("ktc-pa", "range", "cutting_coefficients.tangential_cutting_n_per_mm2", 767e6, names="N/m² (Pa)"),
    edit("diameter-m", "range", "tool.diameter_mm", 0.001, names="tool.diameter_mm"),
    edit("runout-big", "range", "tool.runout_mm", [5.0, 0.0, 0.0, 0.0], names="tool.runout_mm[0]"),
    edit("speed-huge", "range", "cutting.spindle_speed_rpm", 1e6),
    edit("clamp-huge", "range", "fixture.clamp_forces_n[0]", 6.83e8),
    edit("friction-35", "range", "fixture.friction_coefficient", 35,
         names="at most 5 (a ratio, no unit); did you give a percentage?"),
    edit("friction-25", "range", "fixture.friction_coefficient", 25,
         names="did you give a percentage?"),
    edit("feed-mm-per-min", "range", "cutting.feed_rate_mm_per_s", 6000, names="did you give mm/min?"),
    edit("fn-huge", "range", "spindle.y.natural_frequency_hz", 1e7),
    edit("beta-huge", "range", "fixture_damping.rayleigh_beta_s", 5),
    edit("element-huge", "range", "fixture.elements.standard.body_radius_mm", 1e5),
    edit("ceiling-huge", "range", "optimizer.upper_bound_ceiling_n", 1e9),
    edit("edge-huge", "range", "cutting_coefficients.radial_edge_n_per_mm", 2.66e4 * 1e3),
    edit("yield-tiny", "range", "workpiece.material.yield_strength_mpa", 0.5, names="did you give GPa?"),
    # --- unusual values: a warning naming the field, and the run goes on ---
    edit("clamp-kn", "unusual", "fixture.clamp_forces_n", [6.83, 4.33], exit=0, names="did you give kN?"),
    edit("poisson-low", "unusual", "workpiece.material.poisson_ratio", 0.02, exit=0),
    edit("zeta-high", "unusual", "spindle.x.damping_ratio", 0.5, exit=0),
    edit("modulus-polymer", "unusual", "workpiece.material.youngs_modulus_gpa", 0.5, exit=0),
    edit("feed-fast", "unusual", "cutting.feed_rate_mm_per_s", 1500, exit=0),
    # --- booleans are not numbers ---
    edit("flutes-true", "boolean", "tool.flutes", True),
    text("depth-yes", "boolean", "axial_depth_mm: 5", "axial_depth_mm: yes", names="cutting.axial_depth_mm"),
    edit("clamp-true", "boolean", "fixture.clamp_forces_n[0]", True),
    edit("friction-false", "boolean", "fixture.friction_coefficient", False),
    edit("particles-true", "boolean", "optimizer.particles", True),
    text("steps-on", "boolean", "steps_per_tooth: 64", "steps_per_tooth: on", names="analysis.steps_per_tooth"),
    edit("name-true", "boolean", "fixture.contacts[0].name", True),
    # --- duplicate keys ---
    text("dup-density", "duplicate", "density_kg_per_m3: 2700", "density_kg_per_m3: 2700\n    density_kg_per_m3: 27",
         names="density_kg_per_m3"),
    text("dup-section", "duplicate", "gravity: true", "gravity: true\ngravity: false", names="gravity"),
    text("dup-flow", "duplicate", "{name: L1, kind: locator", "{name: L1, name: L9, kind: locator", names="name"),
    text("dup-element", "duplicate", "    standard:", "    standard: {body_radius_mm: 1, length_mm: 1, "
         "tip_radius_mm: 1}\n    standard:", names="standard"),
    # --- geometry that cannot be cut as described ---
    edit("depth-beyond-block", "geometry", "cutting.axial_depth_mm", 400, names="block height"),
    edit("depth-beyond-pocket", "geometry", "cutting.axial_depth_mm", 200, names="pocket depth"),
    edit("tool-wider-than-pocket", "geometry", "tool.diameter_mm", 250, names="wider than the pocket",
         and_=(("cutting.radial_depth_mm", 12.5),)),
    edit("contact-in-pocket", "geometry", "fixture.contacts[6].position_mm", [0, 50, 150],
         names="inside the pocket [-100.0, -100.0, 0.0] to [100.0, 100.0, 150.0] mm"),
    edit("pocket-outside", "geometry", "tool_path.pocket.upper_mm", [200, 100, 150], names="tool_path.pocket"),
    edit("radial-over-diameter", "geometry", "cutting.radial_depth_mm", 30),
    edit("contact-off-surface", "geometry", "fixture.contacts[0].position_mm", [-100, -100, -140]),
    edit("pocket-closed", "geometry", "tool_path.pocket.upper_mm", [100, 100, 140],
         names="tool_path.pocket.upper_mm"),
    edit("stripe-parallel", "geometry", "tool_path.stripe_direction", "-x"),
    edit("normal-outward", "geometry", "fixture.contacts[0].normal", [0, 0, -1]),
    edit("block-inverted", "geometry", "workpiece.block.upper_mm", [150, 150, -200], names="workpiece.block"),
    # --- encodings and binary files ---
    raw("latin1", "encoding", POCKET_TEXT.replace("Aluminium", "Alumínio").encode("latin-1"), names="UTF-8"),
    raw("cp1252-quotes", "encoding", POCKET_TEXT.replace("label", "\u201clabel\u201d").replace(
        "Steel 1018", "Steel \u201c1018\u201d").encode("cp1252"), names="UTF-8"),
    raw("utf16-nobom", "encoding", POCKET_TEXT.encode("utf-16-le"), names="UTF-16 without a byte-order mark"),
    raw("utf16be-bom-bad-field", "encoding", codecs.BOM_UTF16_BE + POCKET_TEXT.replace(
        "density_kg_per_m3: 2700", "density_kg_per_m3: .nan").encode("utf-16-be"),
        names="workpiece.material.density_kg_per_m3"),
    raw("utf8-bom-bad-field", "encoding", codecs.BOM_UTF8 + POCKET_TEXT.replace(
        "flutes: 4", "flutes: 4.5").encode(), names="tool.flutes"),
    raw("utf32-bom-bad-field", "encoding", POCKET_TEXT.replace("flutes: 4", "flutes: -4").encode("utf-32"),
        names="tool.flutes"),
    raw("binary", "encoding", random.Random(14).randbytes(4096), names="(file)"),
    raw("truncated-utf8", "encoding", POCKET_TEXT.replace("Steel 1018", "Steel é").encode()[:-1] + b"\xc3",
        names="UTF-8"),
    raw("png-bytes", "encoding", b"\x89PNG\r\n\x1a\n" + bytes(range(256)), names="UTF-8"),
    raw("nul-in-text", "encoding", POCKET_TEXT.replace("Steel 1018", "Steel\x001018").encode(), names="NUL"),
    # --- YAML syntax and shape ---
    raw("empty", "syntax", b"", names="(top level)"),
    raw("list-top", "syntax", b"- 1\n- 2\n", names="(top level)"),
    raw("scalar-top", "syntax", b"42\n", names="(top level)"),
    raw("unclosed", "syntax", POCKET_TEXT.replace("[-150, -150, -150]", "[-150, -150, -150").encode(),
        names="not valid YAML"),
    raw("tab-indent", "syntax", POCKET_TEXT.replace("\n  block:", "\n\tblock:").encode(), names="not valid YAML"),
    raw("python-tag", "syntax", b"name: !!python/object/apply:os.system ['echo hi']\n", names="not valid YAML"),
    raw("undefined-alias", "syntax", b"name: *nowhere\n", names="not valid YAML"),
    # --- input-size limits ---
    raw("huge-file", "size", POCKET_TEXT.encode() + b"#" * (1 << 20), names="MAX_FILE_BYTES"),
    raw("deep-5000", "size", b"a: " + b"[" * 5000 + b"]" * 5000 + b"\n", names="MAX_DEPTH"),
    raw("deep-maps", "size", ("x:\n" + "".join(" " * (i + 1) + f"k{i}:\n" for i in range(60)) + " " * 62
                              + "v: 1\n").encode(), names="MAX_DEPTH"),
    raw("billion-laughs", "size", _bomb(), names="MAX_NODES"),
    raw("many-aliases", "size", (b"v: &v 1\nl: [" + b", ".join([b"*v"] * 300) + b"]\n"), names="MAX_ALIASES"),
    raw("recursive-alias", "size", b"a: &a [*a]\n", names="recursive"),
    edit("many-contacts", "size", "fixture.contacts", _contacts(100), names="MAX_CONTACTS"),
    text("50000-contacts", "size", "  contacts:                          # Table 2\n",
         "  contacts:\n" + "".join(f"    - {{name: X{i}, kind: clamp, position_mm: [0, 150, -50], element: "
                                   "standard}\n" for i in range(50_000)), names="MAX_FILE_BYTES"),
    edit("long-name", "strings", "fixture.contacts[0].name", "L" * 100_000, names="MAX_STRING_CHARS"),
    edit("long-description", "strings", "description", "x" * 5000, names="description"),
    edit("nul-name", "strings", "fixture.contacts[0].name", "L\x001", names="control characters"),
    edit("escape-description", "strings", "description", "\x1b[31mred", names="control characters"),
    edit("long-key", "strings", "workpiece.material", {"k" * 2000: 1}, names="field name"),
    # --- derived-work limits: the limit and the setting that drove it ---
    edit("spacing-tiny", "work", "analysis.sample_spacing_mm", 0.001, names="MAX_SAMPLES_PER_PASS"),
    edit("steps-over-schema", "work", "analysis.steps_per_tooth", 5000),
    edit("steps-per-rev", "work", "analysis.steps_per_tooth", 4096, names="MAX_STEPS_PER_REVOLUTION",
         and_=(("tool.flutes", 8),)),
    edit("nonlinear-steps", "work", "analysis.revolutions", 1000, names="MAX_NONLINEAR_STEPS",
         and_=(("analysis.steps_per_tooth", 1024),)),
    edit("largest-array", "work", "analysis.sample_spacing_mm", 0.2, names="MAX_ARRAY_BYTES",
         and_=(("analysis.steps_per_tooth", 4096),)),
    edit("fe-dof", "work", "analysis.flexible.element_size_mm", 0.5, names="MAX_FE_DOF"),
    edit("optimizer-evals", "work", "optimizer.particles", 10000, names="MAX_OPTIMIZER_EVALUATIONS",
         and_=(("optimizer.max_iterations", 100),)),
    edit("flutes-1000", "work", "tool.flutes", 1000),
    edit("harmonics-huge", "work", "analysis.harmonics", 10**6),
    edit("chatter-intervals-huge", "work", "analysis.chatter_intervals", 100_000),
    edit("lobes-speeds-huge", "work", "analysis.lobes_speeds", 10**6),
    edit("helix-slices-huge", "work", "tool.helix_slices", 10**5),
    edit("grid-points-huge", "work", "optimizer.grid_points", 1000),
    edit("revolutions-huge", "work", "analysis.revolutions", 10**7),
    edit("modes-huge", "work", "analysis.flexible.modes", 10**6),
    Case("time-domain-steps", "work", 2, "MAX_TIME_STEPS", edits=(("cutting.feed_rate_mm_per_s", 0.01),),
         argv=("simulate", "{config}", "--no-plots", "--time-domain", "-o", "{out}")),
    # --- types and schema ---
    edit("missing-workpiece", "schema", "workpiece", DELETE),
    edit("missing-density", "schema", "workpiece.material.density_kg_per_m3", DELETE),
    edit("unknown-field", "schema", "tool.diameter_inch", 1.0),
    edit("milling-typo", "schema", "cutting.milling", "clim",
         names="use down or up, or the machinist's climb (= down) or conventional (= up)"),
    edit("flutes-fraction", "schema", "tool.flutes", 4.5),
    edit("density-word", "schema", "workpiece.material.density_kg_per_m3", "heavy"),
    edit("poisson-over", "schema", "workpiece.material.poisson_ratio", 0.6),
    edit("contacts-empty", "schema", "fixture.contacts", []),
    edit("clamps-one-force", "schema", "fixture.clamp_forces_n", [6830]),
    edit("clamp-negative", "schema", "fixture.clamp_forces_n", [-6830, 4330], names="fixture.clamp_forces_n"),
    edit("normal-zero", "schema", "fixture.contacts[0].normal", [0, 0, 0]),
    edit("element-unknown", "schema", "fixture.contacts[0].element", "nosuch"),
    edit("criterion-unknown", "schema", "analysis.criterion", "bogus"),
    edit("chatter-method-unknown", "schema", "analysis.chatter_method", "sd1"),
    edit("position-two", "schema", "fixture.contacts[0].position_mm", [1, 2]),
    edit("speed-negative", "schema", "cutting.spindle_speed_rpm", -2500),
    edit("section-list", "schema", "tool", [1, 2, 3]),
    edit("helix-80", "schema", "tool.helix_angle_deg", 85),
    edit("density-huge-int", "schema", "workpiece.material.density_kg_per_m3", 10**400, names="density_kg_per_m3"),
    # --- command-line arguments ---
    cli("clamp-forces-nan", ("static", "{config}", "--no-plots", "-o", "{out}", "--clamp-forces", "nan,4330"),
        names="--clamp-forces"),
    cli("clamp-forces-inf", ("static", "{config}", "--no-plots", "-o", "{out}", "--clamp-forces", "inf,inf"),
        names="--clamp-forces"),
    cli("clamp-forces-three", ("static", "{config}", "--no-plots", "-o", "{out}", "--clamp-forces", "1,2,3"),
        names="--clamp-forces"),
    cli("clamp-forces-word", ("static", "{config}", "--no-plots", "-o", "{out}", "--clamp-forces", "abc"),
        names="--clamp-forces"),
    cli("clamp-forces-negative", ("static", "{config}", "--no-plots", "-o", "{out}", "--clamp-forces=-5,4330"),
        names="--clamp-forces"),
    cli("pass-zero", ("static", "{config}", "--no-plots", "-o", "{out}", "--pass", "0"), names="--pass"),
    cli("pass-999", ("static", "{config}", "--no-plots", "-o", "{out}", "--pass", "999"), names="--pass"),
    cli("pass-nan", ("static", "{config}", "--no-plots", "-o", "{out}", "--pass", "nan"), names="--pass"),
    cli("pass-huge", ("static", "{config}", "--no-plots", "-o", "{out}", "--pass", "9" * 400), names="--pass"),
    cli("config-missing", ("static", "{config}.nosuch", "--no-plots"), names="cannot be read"),
    cli("config-folder", ("static", "{dir}", "--no-plots"), names="cannot be read"),
    cli("unknown-option", ("static", "{config}", "--bogus"), names="--bogus"),
    cli("no-config", ("static",), names="Missing argument 'config'"),
    cli("criterion-bogus", ("stability", "{config}", "--no-plots", "--criterion", "bogus"), names="--criterion"),
    cli("upper-bound-inf", ("optimize", "{config}", "--no-plots", "--upper-bound-n", "inf"), names="upper_bound_n"),
    cli("tolerance-nan", ("optimize", "{config}", "--no-plots", "--tolerance", "nan"), names="tolerance"),
    cli("particles-one", ("optimize", "{config}", "--no-plots", "--particles", "1"), names="--particles"),
    cli("particles-huge", ("optimize", "{config}", "--no-plots", "--particles", "100000000"), names="particles"),
    cli("method-bogus", ("optimize", "{config}", "--no-plots", "--method", "bogus"), names="--method"),
    cli("bounds-reversed", ("optimize", "{config}", "--no-plots", "--lower-bound-n", "9000"),
        names="lower_bound_n"),
    cli("pass-range-reversed", ("optimize", "{config}", "--no-plots", "--pass", "5-2"), names="--pass"),
    cli("modes-zero", ("modal", "{config}", "--no-plots", "--modes", "0"), names="--modes"),
    cli("modes-huge-flexible", ("modal", "{config}", "--no-plots", "--model", "flexible", "--modes", "100000"),
        names="MAX_MODES"),
    cli("model-bogus", ("simulate", "{config}", "--no-plots", "--model", "bogus"), names="--model"),
    cli("command-bogus", ("frobnicate", "{config}"), names="frobnicate"),
    # --- output faults: exit 5 naming the path and the reason ---
    cli("out-is-folder", ("static", "{config}", "--no-plots", "-o", "{dir}"), exit=5, names="is a folder", cls="io"),
    cli("out-parent-is-file", ("static", "{config}", "--no-plots", "-o", "{config}/x.h5"), exit=5,
        names="not a folder", cls="io"),
    cli("out-under-proc", ("static", "{config}", "--no-plots", "-o", "/proc/clampopt-nosuch/x.h5"), exit=5,
        names="/proc/clampopt-nosuch", cls="io"),
]


def _set(d, path: str, value) -> None:
    keys = [int(k) if k.isdigit() else k for k in re.findall(r"[^.\[\]]+", path)]
    for k in keys[:-1]:
        d = d[k]
    if value is DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


def file_bytes(case: Case, base: dict) -> bytes:
    """The configuration file of a case (``base``: the parsed example, not changed)."""
    import copy

    import yaml

    if case.data is not None:
        return case.data
    if case.subs:
        out = POCKET_TEXT
        for old, new, count in case.subs:
            assert old in out, old
            out = out.replace(old, new, count)
        return out.encode()
    d = copy.deepcopy(base)
    for path, value in case.edits:
        _set(d, path, value)
    return yaml.safe_dump(d, allow_unicode=True, width=10**9).encode()
