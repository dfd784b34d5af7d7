"""G-code tool paths (docs/model.md Section 9.5): the reader and its refusals, the in-process
workpiece against closed-form swept volumes, the engagement against closed-form immersions,
passes from a program, and the exported stripe program against the stripe generator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from clampopt.cli import main
from clampopt.io.config import load_config
from clampopt.model.cutting import cutting_force_pass_frame, mean_force_closed_form
from clampopt.model.geometry import Box
from clampopt.registry import PASS_SOURCES
from clampopt.toolpath.gcode import GcodeError, parse_program
from clampopt.toolpath.passes import build_gcode_tool_path

from .conftest import POCKET

R_MM = 12.7  # the example's cutter radius
BLOCK = Box(np.array([-0.15, -0.15, -0.15]), np.array([0.15, 0.15, 0.15]))
HEADER = "%\nG21 G90 G17 G94\nT1 M6\nS2500 M3\nG0 X-200 Y0 Z160\n"


def tool_path(body: str, passes: str = "moves", resolution_mm: float = 0.5, header: str = HEADER):
    """A program (workpiece frame, mm) on the example's block and cutter."""
    return build_gcode_tool_path(Path("<test>"), (0, 0, 0), BLOCK, R_MM * 1e-3, 4, 2500.0, resolution_mm * 1e-3,
                                 passes, np.full(3, -0.5), np.full(3, 0.5), text=header + body + "M30\n")


def gcode_config(tmp_path: Path, program: str, edit=None, passes: str = "moves") -> Path:
    """configs/pocket.yaml with its tool path replaced by ``program`` (written next to it)."""
    d = yaml.safe_load(POCKET.read_text())
    d.pop("tool_path")
    for key in ("feed_rate_mm_per_s", "axial_depth_mm", "radial_depth_mm", "milling"):
        d["cutting"].pop(key)
    d["gcode"] = {"program": "prog.nc", "program_zero_mm": [0, 0, 0], "passes": passes,
                  "safe_box_mm": {"lower_mm": [-400, -400, -150], "upper_mm": [400, 400, 400]}}
    if edit:
        edit(d)
    (tmp_path / "prog.nc").write_text(program)
    p = tmp_path / "case.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


# --------------------------------------------------------------------------- the reader


def test_reader_units_modes_arcs_and_words_without_motion():
    prog = parse_program("%\nO1234\nG0 X0 Y0 Z0 (positioning: the start is not known)\n"
                         "N10 G20 G91 (inch, incremental) ; comment\nG0 X1 Y1 Z1\nG90 G21 M8 G54 G64\n"
                         "G1 X10 Y0 Z0 F600\nG2 X20 Y0 R5\nG3 X20 Y0 I-5 J0\nG91.1\nM5 M9\nM30\n%\nG1 X99\n")
    kinds = [m.kind for m in prog.moves]
    assert kinds == ["rapid", "line", "arc", "arc"]  # nothing after the end marker
    np.testing.assert_allclose(prog.moves[0].end_mm, [25.4, 25.4, 25.4])  # inch
    assert prog.moves[1].feed_mm_per_min == 600
    half, full = prog.moves[2], prog.moves[3]
    assert half.sweep_rad == pytest.approx(-math.pi) and half.radius_mm == pytest.approx(5)  # G2: clockwise
    assert full.sweep_rad == pytest.approx(2 * math.pi)  # G3 with the end at the start: a full circle
    assert prog.work_offset == "G54"


def test_arc_by_r_takes_the_minor_arc_and_negative_r_the_major():
    minor = parse_program("G0 X0 Y0 Z0\nG3 X10 Y10 R10 F100\n").moves[0]
    major = parse_program("G0 X0 Y0 Z0\nG3 X10 Y10 R-10 F100\n").moves[0]
    assert minor.sweep_rad == pytest.approx(math.pi / 2) and major.sweep_rad == pytest.approx(3 * math.pi / 2)
    np.testing.assert_allclose(minor.center_mm, [0, 10], atol=1e-12)
    np.testing.assert_allclose(major.center_mm, [10, 0], atol=1e-12)


REFUSED = [
    ("G41 D1", "G41", "compensation"), ("G42", "G42", "compensation"), ("G81 Z-5 R1", "G81", "canned"),
    ("G68 X0 Y0 R30", "G68", "rotation"), ("M98 P100", "M98", "subprogram"), ("G65 P9000", "G65", "macro"),
    ("#100=5", "#", "macro"), ("G18", "G18", "G17"), ("G28 Z0", "G28", "reference"), ("G92 X0", "G92", "offset"),
    ("G51 X0 Y0 P2", "G51", "scaling"), ("G95", "G95", "feed per minute"), ("Q5", "Q5", "supported"),
    ("T2 M6", "T2", "one tool"), ("G55", "G55", "work offset"), ("/G1 X5", "/", "block delete"),
    ("G2 X10 Y0 K5 F100", "K5", "G17"),
]


@pytest.mark.parametrize("block, word, why", REFUSED)
def test_refused_words_name_the_line_and_the_word(block, word, why):
    text = "G0 X0 Y0 Z10\nT1 M6\nG54\n" + block + "\n"
    with pytest.raises(GcodeError) as err:
        parse_program(text)
    assert err.value.line == 4 and err.value.word == word
    assert f"line 4: {word}" in str(err.value) and why in str(err.value)


@pytest.mark.parametrize("block, word, why", REFUSED[:4] + REFUSED[-3:])
def test_refused_words_exit_2_without_traceback(tmp_path, capsys, block, word, why):
    cfg = gcode_config(tmp_path, HEADER + "G54\nG0 X0 Y0 Z160\n" + block + "\nM30\n")
    assert main(["info", str(cfg), "--passes"]) == 2
    err = capsys.readouterr().err
    assert "gcode.program" in err and f"line 8: {word}" in err and why in err and "Traceback" not in err


@pytest.mark.parametrize("program, message", [
    (None, "cannot read the program"),
    ("", "no motion"),
    ("%\n(nothing but words)\nG21 G90\nM30\n%\n", "no motion"),
    (HEADER + "G0 X-200 Y0 Z200\nG1 X200 F600\n", "never cuts the workpiece"),
    (HEADER + "G1 X-200 Y0 Z140 F600\nG1 X450 F600\n", "outside the machine-safe box"),
    (HEADER + "G0 X0 Y0 Z140\n", "collision"),
    (HEADER + "M5\nG1 X0 Y0 Z140 F600\n", "spindle off"),
    (HEADER + "S3000\nG1 X0 Y0 Z140 F600\n", "one spindle speed"),
    (HEADER + "G2 X10 Y0 I3 J0 F100\n", "from its centre"),
])
def test_bad_programs_are_clear_errors(tmp_path, capsys, program, message):
    cfg = gcode_config(tmp_path, program or "")
    if program is None:
        (tmp_path / "prog.nc").unlink()
    assert main(["info", str(cfg), "--passes"]) == 2
    err = capsys.readouterr().err
    assert message in err and "gcode.program" in err and "Traceback" not in err


def test_stripe_fields_are_refused_with_a_program(tmp_path, capsys):
    cfg = gcode_config(tmp_path, HEADER + "G1 X-150 Y0 Z140 F600\nG1 X150\n",
                       edit=lambda d: d["cutting"].update(radial_depth_mm=12.5))
    assert main(["info", str(cfg), "--passes"]) == 2
    assert "cutting.radial_depth_mm: not used with gcode" in capsys.readouterr().err


# --------------------------------------------------------------------------- in-process workpiece


def test_straight_slot_removes_its_exact_swept_volume():
    """A slot of length L, depth d from the top: the stadium (2 R L + pi R^2) d. The Z-map samples
    the outline at cell centres: the error is bounded by half a cell times the outline's length."""
    length, depth, cell = 150.0, 5.0, 0.25
    tp = tool_path("G0 X-75 Y0.1\nG1 Z145 F600\nG1 X75\n", resolution_mm=cell)
    exact = (2 * R_MM * length + math.pi * R_MM**2) * depth
    bound = (2 * length + 2 * math.pi * R_MM) * (cell / 2 * math.sqrt(2)) * depth
    removed = tp.move_moments[:, 0].sum() * 1e9
    assert abs(removed - exact) <= bound


def test_circle_by_r_and_by_ij_sweep_the_same_annulus():
    """A full circle of radius rho > R sweeps the annulus 4 pi rho R d; G2 by I/J (one full
    circle) and by R (two half circles) remove the same material."""
    rho, depth = 40.0, 5.0
    by_ij = tool_path(f"G0 X{rho} Y0\nG1 Z145 F600\nG2 X{rho} Y0 I{-rho} J0\n", resolution_mm=0.25)
    by_r = tool_path(f"G0 X{rho} Y0\nG1 Z145 F600\nG2 X{-rho} Y0 R{rho}\nG2 X{rho} Y0 R{rho}\n", resolution_mm=0.25)
    v_ij, v_r = by_ij.move_moments[:, 0].sum(), by_r.move_moments[:, 0].sum()
    # the entry plunge at (rho, 0) removes its disc inside the annulus: nothing extra
    exact = 4 * math.pi * rho * R_MM * depth * 1e-9
    assert v_ij == pytest.approx(v_r, rel=1e-12)
    assert v_ij == pytest.approx(exact, rel=2e-3)
    np.testing.assert_allclose(by_ij.zmap_before(len(by_ij.rows)).height_m,
                               by_r.zmap_before(len(by_r.rows)).height_m, atol=1e-15)


def test_mass_properties_are_the_block_minus_the_removed_box():
    """A slot crossing the whole block leaves a block minus a box (the cutter's ends outside):
    the Z-map's mass, centre of mass and inertia equal the exact box-difference ones when the
    slot's edges lie on cell edges."""
    tp = tool_path("G0 X-170 Y0.3\nG0 Z140\nG1 X170 F600\n", resolution_mm=0.2)
    from clampopt.model.geometry import Workpiece
    from clampopt.toolpath.passes import GcodeWorkpiece

    wp = GcodeWorkpiece(BLOCK, 2700.0, tp)
    exact = Workpiece(BLOCK, 2700.0, None).mass_properties(
        [Box(np.array([-0.15, -0.0124, 0.14]), np.array([0.15, 0.013, 0.15]))])
    got = wp.after_all_passes()
    assert got.mass_kg == pytest.approx(exact.mass_kg, rel=1e-12)
    np.testing.assert_allclose(got.center_of_mass_m, exact.center_of_mass_m, atol=1e-12)
    np.testing.assert_allclose(got.inertia_kg_m2, exact.inertia_kg_m2, rtol=1e-10, atol=1e-12)


# --------------------------------------------------------------------------- engagement


def engagement_along(tp, pass_index=1, spacing=0.01):
    return tp.pass_samples(pass_index, spacing, 2700.0)


def test_full_width_slot_is_a_180_degree_immersion():
    s = engagement_along(tool_path("G0 X-100 Y0\nG1 Z145 F600\nG1 X100\n"))
    for e in s.engagement[1:]:
        np.testing.assert_allclose(e.arcs_rad, [[0.0, math.pi]], atol=1e-9)
        assert e.axial_depth_m == pytest.approx(0.005, abs=1e-12)


def test_half_immersion_side_cut_and_the_milling_mode():
    """A slot, then a parallel cut one radius aside: 90 degrees on the side where the material
    is. Moving +x with M3 and the material on -y (the right of the feed): down milling
    [pi/2, pi]; with M4 the same cut is up milling [0, pi/2]. (Within a radius of the slot's
    rounded end the immersion grows: the positions compared stay clear of it.)"""
    body = "G0 X-100 Y0\nG1 Z145 F600\nG1 X100\nG0 Z160\nG0 X-100 Y-12.7\nG1 Z145\nG1 X100\n"
    down = engagement_along(tool_path(body), 2)
    up = engagement_along(tool_path(body, header=HEADER.replace("M3", "M4")), 2)
    for e in down.engagement[1:-2]:
        np.testing.assert_allclose(e.arcs_rad, [[math.pi / 2, math.pi]], atol=1e-9)
    for e in up.engagement[1:-2]:
        np.testing.assert_allclose(e.arcs_rad, [[0.0, math.pi / 2]], atol=1e-9)
    f_down = cutting_force_pass_frame(CUT, np.linspace(0, 0.024, 400), engagement=down.engagement[5]).mean(axis=0)
    np.testing.assert_allclose(f_down[:2], mean_force_closed_form(CUT, 0.005, [[math.pi / 2, math.pi]],
                                                                  down.engagement[5].feed_per_tooth_m), rtol=1e-2)


def test_arc_with_constant_radial_depth_has_the_closed_form_immersion():
    """A circular pocket of radius r_b = rho_1 + R widened by a counter-clockwise circle of
    tool-centre radius rho_2 (M3, material outside: down milling): a rim point is in material
    where |c + R u| > r_b, i.e. phi_st = pi - arccos((r_b^2 - rho_2^2 - R^2) / (2 rho_2 R)),
    phi_ex = pi, the same all round."""
    rho1, rho2 = 30.0, 38.0
    body = (f"G0 X{rho1} Y0\nG1 Z145 F600\nG3 X{rho1} Y0 I{-rho1} J0\nG1 X{rho2}\nG3 X{-rho2} Y0 R{rho2}\n")
    tp = tool_path(body)
    s = engagement_along(tp, tp.n_passes)
    rb = rho1 + R_MM
    st = math.pi - math.acos((rb**2 - rho2**2 - R_MM**2) / (2 * rho2 * R_MM))
    for e in s.engagement[1:-1]:
        np.testing.assert_allclose(e.arcs_rad, [[st, math.pi]], atol=1e-8)


def test_air_cut_has_no_engagement_and_zero_force():
    tp = tool_path("G0 X-100 Y0\nG1 Z145 F600\nG1 X100\nG1 Z151\nG1 X-100 Y60\n")
    assert tp.n_passes == 1  # the feed move at Z151, above the top face, cuts nothing: not a pass
    from clampopt.toolpath.engagement import engagement_at
    from clampopt.toolpath.source import pass_frame_rows

    air = engagement_at(tp.index, 3, 0.5, pass_frame_rows((-1.0, 0.0), True), BLOCK, R_MM * 1e-3, 1e-4)
    assert air.in_air
    assert np.all(cutting_force_pass_frame(CUT, np.linspace(0, 0.024, 64), engagement=air) == 0.0)


# --------------------------------------------------------------------------- passes


def test_passes_merge_collinear_moves_and_group_levels():
    body = ("G0 X-100 Y0\nG1 Z145 F600\nG1 X0\nG1 X100\nG1 Y40\nG0 Z160\nG0 X-100 Y-40\nG1 Z140\nG1 X100\n"
            "G2 X100 Y0 R20\n")
    moves = tool_path(body)
    assert moves.n_passes == 4  # the collinear pair merged; the plunge joins its stripe
    levels = tool_path(body, passes="levels")
    assert levels.n_passes == 2 and levels.level_and_stripe(2) == (2, 1)


def test_make_reads_the_pass_count_from_the_program(tmp_path, capsys):
    cfg = gcode_config(tmp_path, HEADER + "G0 X-170 Y0\nG0 Z140\nG1 X0 F600\nG1 Y50\nG1 X-150\n")
    assert main(["info", str(cfg), "--passes"]) == 0
    assert capsys.readouterr().out.strip() == "3"


# --------------------------------------------------------------------------- cross-check


def test_exported_program_reproduces_the_generators_mass_properties(shoulder):
    stripes, gcode, _ = shoulder
    assert gcode.tool_path.n_passes == stripes.tool_path.n_passes == 480
    for k in (1, 240, 480):
        a, b = stripes.workpiece.at_pass(k), gcode.workpiece.at_pass(k)
        assert b.mass_kg == pytest.approx(a.mass_kg, rel=1e-3)
        assert np.max(np.abs(b.center_of_mass_m - a.center_of_mass_m)) <= 1e-3 * 0.3
        np.testing.assert_allclose(b.inertia_kg_m2, a.inertia_kg_m2, rtol=0, atol=1e-3 * np.abs(a.inertia_kg_m2).max())


def test_exported_program_reproduces_the_generators_engagement(shoulder):
    """Along pass 1 the angles agree within 2 degrees and the axial depth exactly, up to one
    tool radius before the far face: there the real cutter leaves the material (the exit
    transient, then an air cut) while the generator keeps the full cut to the face."""
    stripes, gcode, _ = shoulder
    a = PASS_SOURCES.get("stripes")(stripes, 1, 0.01)
    b = PASS_SOURCES.get("gcode")(gcode, 1, 0.01)
    x_exit = 0.15 - R_MM * 1e-3
    compared = 0
    for ea, pa in zip(a.engagement, a.tool_point_m):
        if pa[0] > x_exit:
            continue
        i = int(np.argmin(np.linalg.norm(b.tool_point_m[:, :2] - pa[:2], axis=1)))
        assert np.linalg.norm(b.tool_point_m[i, :2] - pa[:2]) < 1e-9
        assert np.degrees(np.abs(b.engagement[i].arcs_rad - ea.arcs_rad)).max() < 2.0
        assert b.engagement[i].axial_depth_m == pytest.approx(ea.axial_depth_m, abs=1e-12)
        compared += 1
    assert compared >= 29
    assert b.engagement[-1].in_air  # the tool centre on the far face: its advancing half is outside


@pytest.mark.slow
def test_exported_program_reproduces_the_first_pass_optimum(shoulder, tmp_path):
    stripes, gcode, root = shoulder
    from clampopt.api import optimize_options, run_optimize

    out = []
    for case in (stripes, gcode):
        out.append(run_optimize(case, 1, optimize_options(case, criterion="liftoff-restraint")).result)
    na, nb = (float(np.linalg.norm(r.clamp_forces_n)) for r in out)
    assert nb == pytest.approx(na, rel=0.02)


CUT = load_config(POCKET).cutting


# --------------------------------------------------------------------------- commands on a program

SMALL = HEADER + "G0 X-170 Y0\nG0 Z145\nG1 X170 F6000\nG0 Z160\nG0 X-170 Y-12.7\nG1 Z145 F6000\nG1 X170\n"


def test_toolpath_command_writes_passes_engagement_and_height_map(tmp_path, capsys):
    import h5py

    cfg = gcode_config(tmp_path, SMALL)
    out = tmp_path / "tp" / "toolpath.h5"
    assert main(["toolpath", str(cfg), "--pass", "2", "-o", str(out)]) == 0
    assert (tmp_path / "tp" / "toolpath.png").exists()
    with h5py.File(out) as f:
        g = f["toolpath"]
        for name, ds in list(g.items()) + list(g["pass"].items()) + list(g["workpiece"].items()):
            if isinstance(ds, h5py.Dataset):
                assert "units" in ds.attrs, name
        np.testing.assert_allclose(g["pass_start_m"][0], [-0.17, 0.0, 0.145])
        removed = g["removed_volume_m3"][()]
        # a slot through the block (0.5 mm cells: its two sides sampled within half a cell)
        assert removed[0] == 0.0 and abs(removed[1] - 0.3 * 0.0254 * 0.005) <= 2 * 0.3 * 0.00025 * 0.005
        arcs = g["pass/arc_angles_rad"][()]
        inside = np.abs(g["pass/tool_point_m"][:, 0]) < 0.15 - R_MM * 1e-3
        np.testing.assert_allclose(arcs[inside, 0], np.tile([math.pi / 2, math.pi], (int(inside.sum()), 1)), atol=1e-9)
        h = g["workpiece/height_m"][()]
        assert h.min() == pytest.approx(0.145) and h.max() == pytest.approx(0.15)


def test_gcode_export_of_the_example_and_its_refusal_for_a_program(tmp_path, capsys):
    out = tmp_path / "stripes.nc"
    assert main(["toolpath", str(POCKET), "--gcode", str(out)]) == 0
    prog = parse_program(out.read_text())
    assert sum(m.kind == "line" and m.end_mm[2] == m.start_mm[2] for m in prog.moves) == 480
    cfg = gcode_config(tmp_path, SMALL)
    assert main(["toolpath", str(cfg), "--gcode", str(tmp_path / "again.nc")]) == 2
    assert "stripe generator" in capsys.readouterr().err and not (tmp_path / "again.nc").exists()


@pytest.mark.slow
def test_every_command_runs_on_a_program(tmp_path, capsys):
    cfg = gcode_config(tmp_path, SMALL)
    for argv in (["static", "--pass", "2"], ["modal", "--pass", "all", "--no-plots"],
                 ["stability", "--pass", "2", "--criterion", "liftoff-restraint", "--no-plots"],
                 ["simulate", "--pass", "first", "--no-plots"],
                 ["optimize", "--pass", "all", "--criterion", "liftoff-restraint", "--no-plots", "--quiet"],
                 ["schedule"]):
        code = main([argv[0], str(cfg)] + argv[1:])
        assert code in (0, 3, 4), argv  # 4: the full slot of pass 1 chatters at 5 mm (a result)
    assert main(["simulate", str(cfg), "--time-domain"]) == 2
    err = capsys.readouterr().err
    assert "--time-domain follows the stripe generator" in err and "Traceback" not in err


@pytest.mark.slow
def test_statics_between_knots_match_exact_solves_along_a_level():
    """A level of the offset-contour example loses 0.7 % of the block's mass along its pass: the
    statics solved at the knots (every 0.05 % of mass) and interpolated in between stay within
    1e-5 of exact solves at every position (measured 1.5e-6)."""
    from clampopt.model.response import pass_setup, static_along_pass

    case = load_config(POCKET.with_name("pocket-gcode.yaml"))
    setup = pass_setup(case, 2)
    assert 2 < len(setup.static_knots) < setup.n_positions
    fast = static_along_pass(setup, [7000, 19000])
    exact = static_along_pass(setup, [7000, 19000], exact=True)
    scale = np.abs(exact.normal_force_n).max()
    assert np.abs(fast.normal_force_n - exact.normal_force_n).max() < 1e-5 * scale
    assert np.abs(fast.tangential_force_n - exact.tangential_force_n).max() < 1e-5 * scale


def test_the_program_text_is_part_of_the_input_digest(tmp_path):
    """`--skip-existing` must recompute after an edit of the program, not only of the config."""
    from clampopt.io.results import input_digest

    cfg = gcode_config(tmp_path, SMALL)
    before = input_digest(load_config(cfg), {})
    (tmp_path / "prog.nc").write_text(SMALL.replace("F6000", "F3000"))
    after = input_digest(load_config(cfg), {})
    assert before["input_config_sha256"] != after["input_config_sha256"]


def test_a_cut_through_the_base_engages_the_material_above_it_only():
    """A tip 5 mm below the block's base (z = -150 mm) cutting through the block: the flutes
    meet the column from the base up, 300 mm, not the 305 mm from the tip to the top."""
    tp = build_gcode_tool_path(Path("<test>"), (0, 0, 0), BLOCK, R_MM * 1e-3, 4, 2500.0, 0.5e-3, "moves",
                               np.full(3, -0.5), np.full(3, 0.5),
                               text=HEADER + "G0 X-200 Y0\nG0 Z-155\nG1 X200 F600\nM30\n")
    s = engagement_along(tp)
    inside = [e for e, p in zip(s.engagement, s.tool_point_m) if abs(p[0]) < 0.15 - R_MM * 1e-3]
    assert inside and all(e.axial_depth_m == pytest.approx(0.3, abs=1e-12) for e in inside)


def test_a_program_s_passes_are_labelled_without_stripes(pocket):
    """Issue 29: a G-code pass was labelled 'pass 3 (level 3, stripe 1)' though a program has no
    stripes; the stripe generator's passes keep 'level L, stripe S'."""
    from clampopt.runs._common import headline

    body = ("G0 X-100 Y0\nG1 Z145 F600\nG1 X0\nG1 X100\nG1 Y40\nG0 Z160\nG0 X-100 Y-40\nG1 Z140\nG1 X100\n"
            "G2 X100 Y0 R20\n")
    levels, moves = tool_path(body, passes="levels"), tool_path(body)
    assert levels.pass_label(2) == "level 2"
    assert moves.pass_label(4) == "level 2, cut 2 of the level"
    assert "stripe" not in levels.pass_label(2) + moves.pass_label(3)
    assert pocket.workpiece.tool_path.pass_label(17) == "level 2, stripe 1"
    assert "pass 17 (level 2, stripe 1)" in headline(pocket, 17, "x")


def test_toolpath_plot_draws_a_helix_as_a_helix(tmp_path, monkeypatch):
    """Issue 29: toolpath.png joined the sampled positions of a helical entry (10 mm apart on a
    20 mm radius) by straight lines, a polygon. The pass is drawn through its segments: every
    vertex on the circle, none further apart than a 10 degree arc."""
    from clampopt.api import run_toolpath
    from clampopt.io.plots import toolpath as toolpath_plot

    prog = HEADER + "G0 X20 Y0\nG0 Z150\nG3 X20 Y0 I-20 J0 Z146 F3000\nG3 X20 Y0 I-20 J0\nG0 Z160\n"
    case = load_config(gcode_config(tmp_path, prog))
    run = run_toolpath(case, 1)
    shown = {}
    monkeypatch.setattr(toolpath_plot, "_save", lambda fig, path: shown.setdefault("fig", fig))
    run.plot(tmp_path / "toolpath.h5")
    line = next(ln for ln in shown["fig"].axes[0].get_lines() if ln.get_label() == "pass 1")
    xy = np.column_stack([line.get_xdata(), line.get_ydata()])  # mm
    np.testing.assert_allclose(np.hypot(xy[:, 0], xy[:, 1]), 20.0, atol=1e-6)
    assert np.max(np.hypot(*np.diff(xy, axis=0).T)) <= 20.0 * np.radians(10.0) + 1e-9
    samples = run.samples.tool_point_m[:, :2] * 1e3
    assert np.max(np.hypot(*np.diff(samples, axis=0).T)) > 5.0  # the samples alone: a coarse polygon


def test_every_stripe_run_says_the_generator_is_an_idealisation_and_by_how_much(pocket, tmp_path, capsys):
    """Issue 29: the generator's tool axis runs on the pocket boundary, so its exported program
    cuts a pocket one diameter longer along the feed and a radius wider on the first stripe's
    side, and a level's first stripe is a full slot (180°) where the model books the radial depth
    (12.47 mm of 25.4: 89°). Every run on a stripe configuration says so (stderr, not with
    --quiet), the exported program carries the note; a program's runs do not."""
    from clampopt.toolpath.stripes import stripe_idealisation

    ideal = stripe_idealisation(pocket)
    r_mm = pocket.cutting.diameter_m / 2 * 1e3
    np.testing.assert_allclose(ideal.pocket_mm[:, :2], [[-100, -100], [100, 100]])
    np.testing.assert_allclose(ideal.swept_mm[:, 0], [-100 - r_mm, 100 + r_mm], atol=1e-9)  # along the feed
    assert ideal.swept_mm[1, 1] - ideal.swept_mm[0, 1] == pytest.approx(200 + r_mm, abs=0.5)  # across
    assert ideal.first_stripe_immersion_deg == pytest.approx(180.0)
    booked = np.degrees(np.arccos(1 - 2 * pocket.cutting.radial_depth_m / pocket.cutting.diameter_m))
    assert ideal.booked_immersion_deg == pytest.approx(booked) and booked < 90
    assert main(["static", str(POCKET), "--no-plots", "-o", str(tmp_path / "s.h5")]) == 0
    assert "note: the stripe generator is an idealisation" in capsys.readouterr().err
    assert main(["info", str(POCKET), "--passes"]) == 0
    assert capsys.readouterr().err == ""  # the Makefile's pass count: no note
    out = tmp_path / "stripes.nc"
    assert main(["toolpath", str(POCKET), "--gcode", str(out)]) == 0
    assert "(note: the stripe generator is an idealisation" in out.read_text()
    capsys.readouterr()
    cfg = gcode_config(tmp_path, SMALL)
    assert main(["info", str(cfg)]) == 0
    assert "idealisation" not in capsys.readouterr().err
