"""Pass-by-pass studies a user can trust (issue 15): results know their inputs (input digest),
``--skip-existing`` reuses only matching passes, ``schedule`` refuses mixed inputs and names
missing passes (exit 6), partial studies, progress on stderr, ``info``, ``schema``, the
field reference, consistency of the process inputs, and ``make``/Snakemake giving the same
schedule."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from clampopt.cli import main
from clampopt.io.config import ConfigError, parse_config

from .conftest import COARSE_FLEXIBLE, POCKET, ROOT

EXIT_MISSING_PASSES = 6


def small_dict() -> dict:
    """The pocket with a 2-level x 2-stripe pocket (4 passes), the fast criterion, a small PSO."""
    d = yaml.safe_load(POCKET.read_text())
    # 26 mm wide: two 13 mm stripes, and wide enough for the 25.4 mm tool
    d["tool_path"]["pocket"] = {"lower_mm": [-100, 74, 140], "upper_mm": [100, 100, 150]}
    d["tool_path"]["radial_step_mm"] = 13.0
    d["cutting"]["radial_depth_mm"] = 13.0
    d["optimizer"].update(method="pso", particles=6, max_iterations=3)
    d["analysis"]["criterion"] = "liftoff-restraint"
    return d


def write(tmp_path: Path, d: dict, stem: str = "small") -> Path:
    p = tmp_path / f"{stem}.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def schedule_forces(tmp_path: Path, stem: str = "small") -> np.ndarray:
    with h5py.File(tmp_path / "results" / stem / "schedule.h5") as f:
        return f["schedule/clamp_forces_n"][()]


def mtimes(tmp_path: Path, stem: str = "small") -> dict[int, int]:
    folder = tmp_path / "results" / stem
    return {int(p.parent.name.split("-")[1]): p.stat().st_mtime_ns for p in folder.glob("pass-*/optimize.h5")}


@pytest.mark.slow
def test_edited_config_recomputes_and_unchanged_reuses(tmp_path, capsys):
    cfg = write(tmp_path, small_dict())
    assert main(["optimize", str(cfg), "--pass", "1-3", "--skip-existing", "--quiet"]) == 0
    assert "recomputing 3 (no result: pass 1-3)" in capsys.readouterr().out
    first = mtimes(tmp_path)
    assert main(["schedule", str(cfg), "--pass", "1-3", "--no-plots"]) == 0
    before = schedule_forces(tmp_path)
    # unchanged config, comments and layout changed only: every pass reused
    cfg.write_text("# a comment\n" + cfg.read_text())
    assert main(["optimize", str(cfg), "--pass", "1-3", "--skip-existing", "--quiet"]) == 0
    assert "reusing 3 of 3 passes" in capsys.readouterr().out
    assert mtimes(tmp_path) == first
    # an edited value: every pass recomputed, the reason named, the schedule's forces change
    d = small_dict()
    d["cutting"]["spindle_speed_rpm"] = 9000.0
    write(tmp_path, d)
    assert main(["schedule", str(cfg), "--pass", "1-3", "--no-plots"]) == 2
    assert "computed from a different configuration" in capsys.readouterr().err
    assert main(["optimize", str(cfg), "--pass", "1-3", "--skip-existing", "--quiet"]) == 0
    assert "recomputing 3 (configuration changed: pass 1-3)" in capsys.readouterr().out
    assert all(mtimes(tmp_path)[k] != first[k] for k in (1, 2, 3))
    assert main(["schedule", str(cfg), "--pass", "1-3", "--no-plots"]) == 0
    after = schedule_forces(tmp_path)
    assert after.shape == before.shape == (3, 2)
    assert not np.allclose(after, before)


@pytest.mark.slow
def test_partial_schedule_missing_and_mixed_passes(tmp_path, capsys):
    cfg = write(tmp_path, small_dict())
    assert main(["optimize", str(cfg), "--pass", "1-2", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["schedule", str(cfg), "--pass", "1-2", "--no-plots"]) == 0
    with h5py.File(tmp_path / "results" / "small" / "schedule.h5") as f:
        assert list(f["schedule/pass_index"][()]) == [1, 2]
        digests = [d.decode() for d in f["schedule/pass_input_digest"][()]]
    assert len(set(digests)) == 1 and len(digests[0]) == 64
    capsys.readouterr()
    assert main(["schedule", str(cfg), "--no-plots"]) == EXIT_MISSING_PASSES
    err = capsys.readouterr().err
    assert "2 of 4 passes have no result yet: pass 3-4" in err
    assert f"clampopt optimize {cfg} --pass 3-4 --skip-existing" in err
    # pass 2 again with another seed: a mix of options, refused unless accepted
    assert main(["optimize", str(cfg), "--pass", "2", "--seed", "5", "--quiet", "--no-plots"]) == 0
    capsys.readouterr()
    assert main(["schedule", str(cfg), "--pass", "1-2", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "pass 2: options differ from pass 1's: settings.seed 5 (not 0)" in err
    assert main(["schedule", str(cfg), "--pass", "1-2", "--no-plots", "--accept-mixed"]) == 0
    # --skip-existing with the study's options recomputes pass 2 only, saying why
    assert main(["optimize", str(cfg), "--pass", "1-2", "--skip-existing", "--quiet"]) == 0
    assert "recomputing 1 (options changed: pass 2)" in capsys.readouterr().out


@pytest.mark.slow
def test_progress_on_stderr_one_line_per_pass_and_quiet(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("CLAMPOPT_PROGRESS", raising=False)
    cfg = write(tmp_path, small_dict())
    assert main(["optimize", str(cfg), "--pass", "1-3"]) == 0
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.startswith("progress:")]
    assert [ln.split()[2] for ln in lines] == ["1", "2", "3"]  # 'progress: pass k (i of 3) ...'
    assert "(3 of 3)" in lines[-1] and "left" in lines[0]
    assert "progress" not in out and sum(ln.startswith("pass ") for ln in out.splitlines()) == 3
    assert main(["optimize", str(cfg), "--pass", "4", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "pass 4:" in out


@pytest.mark.slow
def test_flexible_modal_reports_its_fe_stages(tmp_path, capsys, monkeypatch):
    """The FE model (a coarse mesh here) shows its four stages on stderr, one plain line each, in
    order; stdout keeps the results; --quiet silences it."""
    monkeypatch.delenv("CLAMPOPT_PROGRESS", raising=False)
    from clampopt.model.modal import FLEXIBLE_STAGES

    out_h5 = tmp_path / "m.h5"
    d = yaml.safe_load(POCKET.read_text())
    d["analysis"].setdefault("flexible", {})["element_size_mm"] = 50  # the stages, not the FE answer, are tested
    coarse = write(tmp_path, d, "coarse")
    assert main(["modal", str(coarse), "--model", "flexible", "--modes", "6", "-o", str(out_h5), "--no-plots"]) == 0
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.startswith("progress: FE model:")]
    assert len(lines) == 4 and all(stage in ln for stage, ln in zip(FLEXIBLE_STAGES, lines))
    assert "(4 of 4)" in lines[-1] and "progress" not in out
    assert main(["modal", str(coarse), "--model", "flexible", "--modes", "6", "-o", str(out_h5), "--no-plots",
                 "--quiet"]) == 0
    assert "progress" not in capsys.readouterr().err


def test_info_reports_the_tool_path_contacts_and_origins(capsys):
    assert main(["info", str(POCKET)]) == 0
    out = capsys.readouterr().out
    # 200 x 200 x 150 mm pocket in a 300 mm cube: 6e6 / 27e6 removed; 2700 kg/m^3 x 0.027 m^3
    assert "passes: 480 (30 levels x 16 stripes" in out
    assert "removed volume fraction after the last pass: 0.2222" in out
    assert "mass at the start of pass 1: 72.900 kg" in out and "finished part: 56.700 kg" in out
    c2 = next(ln for ln in out.splitlines() if ln.strip().startswith("C2 "))
    assert "clamp" in c2 and "standard (spherical-tip: body R 20 mm, L 30 mm, tip R 19.8 mm)" in c2
    assert "analysis.revolutions" in out
    origin = {ln.split()[0]: ln.split()[1] for ln in out.splitlines()[1:] if ln.startswith("  ") and "." in ln.split()[0]}
    assert origin["cutting.spindle_speed_rpm"] == "file" and origin["analysis.revolutions"] == "default"
    assert main(["info", str(POCKET), "--passes"]) == 0
    assert capsys.readouterr().out == "480\n"


def test_info_bad_config_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("workpiece: 1\n")
    assert main(["info", str(bad)]) == 2
    assert "workpiece" in capsys.readouterr().err


def test_schema_and_field_reference_are_current(tmp_path, capsys):
    from clampopt.io.reference import field_reference

    out = tmp_path / "schema.json"
    assert main(["schema", "-o", str(out)]) == 0
    schema = json.loads(out.read_text())
    assert schema["additionalProperties"] is False
    assert set(schema["required"]) >= {"workpiece", "fixture", "tool", "cutting"}
    assert {"tool_path", "gcode"} <= set(schema["properties"])  # exactly one of them (the loader checks)
    assert "milling" in schema["$defs"]["CuttingSpec"]["properties"]
    text = (ROOT / "docs" / "configuration.md").read_text()
    assert text == field_reference(), ("docs/configuration.md is out of date: "
                                       "python -m clampopt.io.reference > docs/configuration.md")
    for field in ("min_locator_force_n", "workpiece_stiffness_n_per_m", "runout_mm", "helix_slices"):
        assert f"`{field}`" in text


def test_version_and_help_on_every_option(capsys):
    from clampopt import __version__
    from clampopt.cli import app
    import typer.main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"clampopt {__version__}\n"
    group = typer.main.get_command(app)
    for name, cmd in group.commands.items():
        for param in cmd.params:
            if param.param_type_name == "option" and param.name != "help":
                assert param.help, f"{name} {param.opts}: no help text"


@pytest.mark.parametrize("edit, path, word", [
    (lambda d: d["cutting"].update(axial_depth_mm=3), "cutting.axial_depth_mm", "below tool_path.depth_per_level_mm"),
    (lambda d: d["tool_path"].update(radial_step_mm=40), "tool_path.radial_step_mm", "leave ribs"),
])
def test_contradicting_process_inputs_are_errors(edit, path, word):
    d = yaml.safe_load(POCKET.read_text())
    edit(d)
    with pytest.raises(ConfigError) as err:
        parse_config(yaml.safe_dump(d), "x.yaml")
    assert any(i.path == path and word in i.allowed for i in err.value.issues)


def test_unusual_process_inputs_warn(tmp_path, capsys):
    d = yaml.safe_load(POCKET.read_text())
    d["cutting"]["radial_depth_mm"] = 6.0
    assert main(["info", str(write(tmp_path, d)), "--passes"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("warning: ") and "cutting.radial_depth_mm = 6 differs from tool_path.radial_step_mm = 12.5" in err


def test_climb_and_conventional_read_as_down_and_up():
    d = yaml.safe_load(POCKET.read_text())
    for word, down in (("climb", True), ("conventional", False), ("up", False)):
        d["cutting"]["milling"] = word
        assert parse_config(yaml.safe_dump(d), "x.yaml").cutting.down_milling is down


def test_flexible_model_decides_over_an_uncertainty_set(tmp_path, capsys):
    """The flexible workpiece decides over an uncertainty set as the rigid body does. The
    friction coefficient is monotone (a smaller cone is a subset of the larger one), so a set
    reaching down to half the configuration's fails where the restraint needs the friction:
    at [8000, 16000] N the coarse flexible pocket holds on its nominal inputs and fails at the
    set's lower end, by restraint, with that scenario's own utilisation (above 1) in the
    verdict; at [12000, 20000] N it holds over the whole set."""
    d = yaml.safe_load(POCKET.read_text())
    d["workpiece"].update(COARSE_FLEXIBLE["workpiece"])  # the coarse flexible pocket (tests/conftest.py)
    d["analysis"].update(COARSE_FLEXIBLE["analysis"])
    cfg = write(tmp_path, d, "flex")
    unc = tmp_path / "unc.yaml"
    mu = float(d["fixture"]["friction_coefficient"])
    unc.write_text(f"uncertainty:\n  friction_coefficient: [{0.5 * mu:g}, {mu:g}]\n")

    def stability(forces, *extra):
        code = main(["stability", str(cfg), "--criterion", "liftoff-restraint", "--clamp-forces", forces,
                     "--no-plots", "-o", str(tmp_path / "s.h5"), *extra])
        return code, capsys.readouterr().out

    assert stability("8000,16000")[0] == 0
    code, out = stability("8000,16000", "--uncertainty", str(unc))
    verdict = next(line for line in out.splitlines() if line.startswith("verdict"))
    assert code == 3 and f"at the scenario mu {0.5 * mu:g}: restraint" in verdict, verdict
    assert float(verdict.split("there, utilisation ")[1].split(";")[0]) > 1.0, verdict
    with h5py.File(tmp_path / "s.h5") as h:
        assert "friction_coefficient" in h.attrs["config_yaml"]
    assert stability("12000,20000", "--uncertainty", str(unc))[0] == 0


def _make(cfg, results, *args, check=True):
    env = dict(os.environ, CI="1")
    return subprocess.run(["make", "-C", str(ROOT), "-j2", "all-passes", f"CONFIG={cfg}", "VENV_DEP=",
                           f"BIN={Path(sys.executable).parent}", f"RESULTS={results}",
                           "OPTIMIZE_ARGS=--no-margins", *args],  # the margins are tested in test_uncertainty
                          env=env, capture_output=True, text=True, check=check)


@pytest.mark.slow
def test_make_ranges_and_chunks_compute_each_pass_once(tmp_path):
    """A shorter range, then a longer one, then another CHUNK: every pass computed exactly
    once, and the schedule equals that of one uninterrupted run."""
    d = small_dict()
    a = write(tmp_path, d, "study")
    results = tmp_path / "results"
    _make(a, results, "PASSES=1-2", "CHUNK=1")
    t12 = mtimes(tmp_path, "study")
    assert sorted(t12) == [1, 2]
    _make(a, results, "CHUNK=3")
    t_all = mtimes(tmp_path, "study")
    assert sorted(t_all) == [1, 2, 3, 4] and all(t_all[k] == t12[k] for k in (1, 2))
    run = _make(a, results, "CHUNK=2")
    assert mtimes(tmp_path, "study") == t_all and "recomputing 0" in run.stdout
    pieces = schedule_forces(tmp_path, "study")
    other = tmp_path / "whole"
    other.mkdir()
    whole_cfg = write(other, d, "study")
    _make(whole_cfg, other / "results")
    assert np.array_equal(pieces, schedule_forces(other, "study"))
    bad = _make(a, results, "N_PASSES=60", check=False)
    assert bad.returncode != 0 and "N_PASSES is gone" in bad.stderr


@pytest.mark.slow
def test_snakemake_and_make_give_the_same_schedule(tmp_path):
    snakemake = shutil.which("snakemake", path=str(Path(sys.executable).parent)) or shutil.which("snakemake")
    if snakemake is None:
        pytest.skip("snakemake is not installed (pip install -e '.[workflow]')")
    d = small_dict()
    for name in ("m", "s"):
        (tmp_path / name).mkdir()
    cfg_m, cfg_s = write(tmp_path / "m", d, "study"), write(tmp_path / "s", d, "study")
    _make(cfg_m, tmp_path / "m" / "results", "CHUNK=2")
    clampopt = Path(sys.executable).parent / "clampopt"
    cmd = [snakemake, "-s", str(ROOT / "workflow" / "Snakefile"), "--cores", "2", "-d", str(tmp_path / "s"),
           "--config", f"CONFIG={cfg_s}", "CHUNK=2", f"RESULTS={tmp_path / 's' / 'results'}", f"CLAMPOPT={clampopt}"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, env=dict(os.environ, CI="1"))
    schedules = []
    for name in ("m", "s"):
        with h5py.File(tmp_path / name / "results" / "study" / "schedule.h5") as f:
            data = {}
            f["schedule"].visititems(lambda k, v: data.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
            schedules.append(data)
    assert schedules[0].keys() == schedules[1].keys()
    for key in schedules[0]:
        a, b = schedules[0][key], schedules[1][key]
        assert np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == "f"), key
    again = subprocess.run(cmd, check=True, capture_output=True, text=True)
    assert "Nothing to be done" in again.stdout + again.stderr


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_info_describes_every_example_config(config, capsys):
    """Every example's elements by their own law's fields (a flat pad has no tip radius) and
    its clamps' actuator ranges."""
    assert main(["info", str(config), "--no-settings"]) == 0
    out = capsys.readouterr().out
    d = yaml.safe_load(config.read_text())
    for c in d["fixture"]["contacts"]:
        law = d["fixture"]["elements"][c["element"]].get("law", "spherical-tip")
        assert f"{c['element']} ({law}:" in out
        if "min_force_n" in c:
            assert f"actuator {c['min_force_n']:g}-{c['max_force_n']:g} N" in out
