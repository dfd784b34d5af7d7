"""Measured FRFs in, fitted modes out (issue 25, docs/measured.md): the forms' conversions,
the fit against known modes, a third-party UFF file, the chatter limit from fitted modes
against the true ones, the example files, bad input."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import yaml

from clampopt.checks.chatter import critical_depth, cutting_point_system, milling_cut
from clampopt.checks.chatter.advice import dynamics_at
from clampopt.checks.stability import PassEvaluator
from clampopt.cli import main
from clampopt.frf.data import FORMS, FrfInputError, MeasuredFRF, from_receptance, to_receptance
from clampopt.frf.fit import fit_modes
from clampopt.frf.formats import read_frf
from clampopt.frf.synthetic import EXAMPLE_MODES, receptance, tap_test, write_text, write_uff
from clampopt.io.config import load_config, modified

from .conftest import POCKET, ROOT

CORPUS = ROOT / "tests" / "corpus" / "frf"
MEASURED = ROOT / "configs" / "measured"


def test_units_scale_to_si_and_name_the_form():
    """Response units over force units: the form and the factor to SI."""
    from clampopt.frf.formats import parse_units

    assert parse_units("m/N", "f") == ("receptance", 1.0)
    assert parse_units("mm/N", "f") == ("receptance", pytest.approx(1e-3))
    assert parse_units("mm/s/N", "f") == ("mobility", pytest.approx(1e-3))
    assert parse_units("g/N", "f") == ("accelerance", pytest.approx(9.80665))
    assert parse_units("m/s^2/lbf", "f") == ("accelerance", pytest.approx(1 / 4.4482216152605))
    assert parse_units("um/kN", "f") == ("receptance", pytest.approx(1e-9))
    with pytest.raises(FrfInputError, match="units 'm/s/V'"):
        parse_units("m/s/V", "f")


def test_the_forms_convert_both_ways_exactly():
    """``H_v = j w H_x``, ``H_a = -w^2 H_x`` and back, to round-off."""
    rng = np.random.default_rng(3)
    f = np.sort(rng.uniform(1.0, 1e4, 300))
    h = rng.normal(size=300) + 1j * rng.normal(size=300)
    for form in FORMS:
        back = to_receptance(f, from_receptance(f, h, form), form)
        np.testing.assert_allclose(back, h, rtol=1e-14, atol=0)
    w = 2 * np.pi * f
    np.testing.assert_allclose(from_receptance(f, h, "accelerance"), -(w**2) * h, rtol=1e-15)
    np.testing.assert_allclose(from_receptance(f, h, "mobility"), 1j * w * h, rtol=1e-15)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("axis", ["x", "y"])
def test_the_fit_recovers_known_modes_from_a_noisy_tap_test(seed, axis):
    """Two modes, 3 % noise on both channels, a double hit, five averages: frequencies within
    0.5 %, damping within 10 %, modal stiffness within 3 % (measured over these six: at
    most 0.02 %, 0.7 % and 0.4 %)."""
    f, h = tap_test(EXAMPLE_MODES[axis], seed=seed)
    fit = fit_modes(MeasuredFRF(f[1:], h[1:], "receptance", f"synthetic {axis} {seed}"), (200.0, 5000.0))
    assert len(fit.modes) == 2
    for m, (fn, k, z) in zip(fit.modes, EXAMPLE_MODES[axis]):
        assert m.natural_frequency_hz == pytest.approx(fn, rel=0.005)
        assert m.damping_ratio == pytest.approx(z, rel=0.10)
        assert m.stiffness_n_per_m == pytest.approx(k, rel=0.03)
    assert fit.error < 0.05


def test_a_third_party_uff_file_is_read(tmp_path):
    """``tests/corpus/frf/dam0.unv`` (murmlgrmpf/uff, the MATLAB readuff/writeuff test file, an
    export of a 1993 measurement system: tests/corpus/frf/SOURCE.md): 26 accelerance FRFs of
    401 points, 0-12.5 Hz, no unit labels (so --units is needed), read as pyuff reads them."""
    import pyuff

    with pytest.raises(FrfInputError, match=r"dam0.unv: dataset 1 \(58.*give --units"):
        read_frf(CORPUS / "dam0.unv")
    frfs = read_frf(CORPUS / "dam0.unv", units="m/s^2/N")
    assert len(frfs) == 26 and {x.form for x in frfs} == {"accelerance"}
    assert frfs[0].frequency_hz[0] == 0.0 and frfs[0].frequency_hz[-1] == pytest.approx(12.5)
    raw = pyuff.UFF(str(CORPUS / "dam0.unv")).read_sets(0)
    np.testing.assert_array_equal(frfs[0].values, np.asarray(raw["data"], complex))
    assert np.all(np.isfinite(frfs[0].receptance_m_per_n()[1:]))  # 0 Hz: no receptance of an accelerance


def test_uff_and_text_written_here_read_back(tmp_path):
    """The example writers round-trip through the readers: UFF 58 in g/N (an accelerance),
    binary UFF 58b in m/s/N (a mobility) and CutPro-style text in m/N, to the files' precision."""
    f = np.linspace(10.0, 4000.0, 400)
    h = receptance(f, EXAMPLE_MODES["x"])
    write_uff(tmp_path / "a.uff", f, from_receptance(f, h, "accelerance") / 9.80665, "g", 1, "tip")
    write_uff(tmp_path / "b.uff", f, 1j * 2 * np.pi * f * h, "m/s", 2, "tip", binary=True)  # 58b, a mobility
    write_text(tmp_path / "r.frf", f, h, "y")
    (a,), (b,), (r,) = read_frf(tmp_path / "a.uff"), read_frf(tmp_path / "b.uff"), read_frf(tmp_path / "r.frf")
    assert (a.form, a.direction, r.form, r.direction) == ("accelerance", "x", "receptance", "y")
    assert (b.form, b.direction) == ("mobility", "y")
    np.testing.assert_allclose(a.receptance_m_per_n(), h, rtol=1e-4)
    np.testing.assert_allclose(b.receptance_m_per_n(), h, rtol=1e-6)
    np.testing.assert_allclose(r.receptance_m_per_n(), h, rtol=1e-7)


def test_the_chatter_limit_from_fitted_modes_is_the_true_one(pocket):
    """The example's critical depth (full discretisation, 60 intervals, position 10 of pass 1)
    with the modes fitted to the synthetic tap tests against the true modes: within 2 % at
    five speeds (measured at most 0.05 %)."""
    fits = {a: fit_modes(read_frf(MEASURED / n)[0], (200.0, 5000.0)) for a, n in (("x", "tool-x.uff"),
                                                                                 ("y", "tool-y.frf"))}

    def spindle(modes):
        return {"spindle": {a: [{"natural_frequency_hz": fn, "stiffness_n_per_m": k, "damping_ratio": z}
                                for fn, k, z in modes[a]] for a in ("x", "y")}}

    fitted = {a: [(m.natural_frequency_hz, m.stiffness_n_per_m, m.damping_ratio) for m in fits[a].modes]
              for a in fits}
    forces = np.array([7845.0, 15161.0])
    for rpm in (2500, 5000, 8000, 11500, 15000):
        speed = {"cutting": {"spindle_speed_rpm": rpm, "feed_rate_mm_per_s": 100.0 * rpm / 2500.0}}
        depths = []
        for modes in (EXAMPLE_MODES, fitted):
            case = modified(pocket, {**speed, **spindle(modes)})
            ev = PassEvaluator(case, 1, "liftoff-restraint")
            system = cutting_point_system(case, ev.setup, dynamics_at(case, ev.setup, forces), 10)
            depths.append(critical_depth(system, rpm, milling_cut(case), 60, rtol=1e-5))
        assert depths[1] == pytest.approx(depths[0], rel=0.02), rpm


def test_fit_frf_writes_the_snippet_and_a_configuration_can_name_the_files(tmp_path, capsys):
    """``clampopt fit-frf`` on the example files: the snippet is a valid ``spindle`` section
    whose modes are those configs/pocket-measured.yaml gets by naming the files
    (``frf_file``), to the snippet's digits; the HDF5 record carries units; the figure is
    written."""
    out = tmp_path / "fit.yaml"
    assert main(["fit-frf", str(MEASURED / "tool-x.uff"), str(MEASURED / "tool-y.frf"), "--band", "200-5000",
                 "-o", str(out)]) == 0
    assert "2 mode(s)" in capsys.readouterr().out
    snip = yaml.safe_load(out.read_text())["spindle"]
    case = load_config(ROOT / "configs" / "pocket-measured.yaml")
    assert [a.axis for a in case.spindle] == ["x", "x", "y", "y"]
    typed = [(m["natural_frequency_hz"], m["stiffness_n_per_m"], m["damping_ratio"]) for a in "xy" for m in snip[a]]
    for ax, (fn, k, z) in zip(case.spindle, typed):
        assert (ax.natural_frequency_hz, ax.stiffness_n_per_m, ax.damping_ratio) == pytest.approx((fn, k, z), rel=1e-3)
    assert {a for a, _ in case.measured_sha256} == {"x", "y"}
    with h5py.File(out.with_suffix(".h5")) as f:
        assert f["x/stiffness_n_per_m"].attrs["units"] == "N/m"
        assert f["x/stabilisation/stable"][()].any()
    assert out.with_suffix(".png").stat().st_size > 10_000


def _text(path, rows, header="Freq Hz\tReal m/N\tImag m/N"):
    path.write_text(header + "\n" + "\n".join("\t".join(f"{v:.8e}" for v in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize("case_", ["no-frf", "decreasing", "nan", "accelerance-as-receptance", "no-mode",
                                   "axes", "units", "columns", "zeros", "uneven", "junk"])
def test_bad_input_is_exit_2_naming_the_file(tmp_path, capsys, case_):
    f = np.arange(2.5, 5000.1, 2.5)
    h = receptance(f, EXAMPLE_MODES["x"])
    rows = np.column_stack([f, h.real, h.imag])
    args = None
    if case_ == "no-frf":
        import pyuff

        ds = pyuff.prepare_58(binary=0, func_type=1, rsp_node=1, rsp_dir=1, ref_node=1, ref_dir=1, ord_data_type=2,
                              abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=1e-3, data=np.sin(np.arange(64.0)),
                              x=np.arange(64) * 1e-3, id1="time", abscissa_spec_data_type=17,
                              ordinate_spec_data_type=12, orddenom_spec_data_type=0)
        pyuff.UFF(str(tmp_path / "t.uff")).write_sets(ds, mode="add")
        args, expect = [str(tmp_path / "t.uff")], "no FRF dataset"
    elif case_ == "decreasing":
        rows[10, 0] = rows[8, 0]
        args, expect = [str(_text(tmp_path / "d.frf", rows))], "not increasing at point 11"
    elif case_ == "nan":
        rows[5, 1] = np.nan
        args, expect = [str(_text(tmp_path / "n.frf", rows))], "point 6"
    elif case_ == "accelerance-as-receptance":
        a = from_receptance(f, h, "accelerance")
        args, expect = [str(_text(tmp_path / "a.frf", np.column_stack([f, a.real, a.imag])))], "looks like an accelerance"
    elif case_ == "no-mode":
        args, expect = [str(_text(tmp_path / "m.frf", rows)), "--band", "1800-2400"], "no mode in 1800-2400 Hz"
    elif case_ == "axes":
        other = np.column_stack([f[:1000], h.real[:1000], h.imag[:1000]])
        args, expect = [str(_text(tmp_path / "x.frf", rows)), str(_text(tmp_path / "y.frf", other))], "give --band"
    elif case_ == "units":
        args, expect = [str(_text(tmp_path / "u.frf", rows, "Freq Hz\tReal\tImag"))], "names no unit"
    elif case_ == "columns":
        args, expect = [str(_text(tmp_path / "c.frf", rows[:, :2], "Freq Hz\tReal m/N"))], "2 columns"
    elif case_ == "zeros":
        rows[:, 1:] = 0.0
        args, expect = [str(_text(tmp_path / "z.frf", rows))], "no response measured"
    elif case_ == "uneven":
        g = np.geomspace(10.0, 5000.0, 2000)
        hh = receptance(g, EXAMPLE_MODES["x"])
        args, expect = [str(_text(tmp_path / "g.frf", np.column_stack([g, hh.real, hh.imag])))], "not evenly spaced"
    else:
        (tmp_path / "j.uff").write_bytes(bytes(range(256)) * 4)
        args, expect = [str(tmp_path / "j.uff")], "j.uff"
    assert main(["fit-frf", *args, "--no-plots", "-o", str(tmp_path / "o.yaml")]) == 2
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err
    assert not (tmp_path / "o.yaml").exists()


def test_a_configuration_naming_a_measured_file_puts_it_in_the_digest(tmp_path, capsys):
    """``spindle.x.frf_file``: the file's content is an input of every result's digest (a
    changed measurement is a changed study), and a file that gives no fit is exit 2 naming the
    field."""
    from clampopt.io.results import input_digest

    cfg = (ROOT / "configs" / "pocket-measured.yaml").read_text().replace("measured/", "")
    (tmp_path / "c.yaml").write_text(cfg)
    for name in ("tool-x.uff", "tool-y.frf"):
        (tmp_path / name).write_bytes((MEASURED / name).read_bytes())
    before = input_digest(load_config(tmp_path / "c.yaml"), {})["input_digest"]
    lines = (tmp_path / "tool-y.frf").read_text().splitlines()
    lines[500] = lines[500].replace("e-", "1e-", 1) if "e-" in lines[500] else lines[500]
    (tmp_path / "tool-y.frf").write_text("\n".join(lines) + "\n")
    assert input_digest(load_config(tmp_path / "c.yaml"), {})["input_digest"] != before
    (tmp_path / "tool-y.frf").write_text("Freq Hz\tReal m/N\tImag m/N\n1 2 3\n")
    assert main(["info", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err
    assert "spindle.y.frf_file" in err and "tool-y.frf" in err and "Traceback" not in err
