"""Configuration validation and the static command through the CLI."""

import h5py
import numpy as np
import pytest

from clampopt.cli import main

from .conftest import POCKET, variant, write_config


def run(args, capsys):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_example_loads(pocket):
    assert pocket.fixture.names == ("L1", "L2", "L3", "L4", "L5", "L6", "C1", "C2")
    assert pocket.fixture.normals[0] == pytest.approx([0, 0, 1])
    assert pocket.fixture.normals[6] == pytest.approx([0, -1, 0])
    assert pocket.cutting.tooth_frequency_hz == pytest.approx(166.6667, rel=1e-5)
    assert pocket.cutting.feed_per_tooth_m == pytest.approx(0.6e-3)


def _contacts(d):
    return d["fixture"]["contacts"]


BAD = [
    ("off surface", lambda d: _contacts(d)[0].update(position_mm=[-100, -100, -147]),
     "fixture.contacts[0].position_mm", "must lie on the workpiece surface"),
    ("normal outward", lambda d: _contacts(d)[3].update(normal=[0, -1, 0]),
     "fixture.contacts[3].normal", "into the workpiece"),
    ("pocket outside", lambda d: d["tool_path"]["pocket"].update(upper_mm=[200, 100, 150]),
     "tool_path.pocket", "inside the block"),
    ("not located", lambda d: _contacts(d).pop(5),
     "fixture.contacts", "translation along (+1"),
    ("unknown field", lambda d: d["cutting"].update(spindle_speed=2500),
     "cutting.spindle_speed", "unknown field"),
    ("wrong type", lambda d: d["cutting"].update(axial_depth_mm="five"),
     "cutting.axial_depth_mm", "valid number"),
    ("no pass", lambda d: d["tool_path"]["pocket"].update(lower_mm=[-100, -100, 150]),
     "tool_path.pocket", "below upper_mm"),
    ("clamp count", lambda d: d["fixture"].update(clamp_forces_n=[1000]),
     "fixture.clamp_forces_n", "one force per clamp"),
    ("unknown element", lambda d: _contacts(d)[1].update(element="huge"),
     "fixture.contacts[1].element", "must be one of"),
    ("unknown chatter method", lambda d: d["analysis"].update(chatter_method="sd1"),
     "analysis.chatter_method", "chatter method 'sd1': use one of fdm, fdm1, sd0"),
]


@pytest.mark.parametrize("label,edit,path,text", BAD, ids=[b[0] for b in BAD])
def test_bad_config_exits_2_with_message(tmp_path, capsys, pocket_dict, label, edit, path, text):
    cfg = write_config(tmp_path, variant(pocket_dict, edit))
    code, out, err = run(["static", cfg, "--no-plots", "-o", tmp_path / "s.h5"], capsys)
    assert code == 2
    assert path in err and text in err
    assert "Traceback" not in err
    assert not (tmp_path / "s.h5").exists()


def test_rotation_left_free_is_named(tmp_path, capsys, pocket_dict):
    # L4 and L5 on the same vertical line: rotation about that line is free... move L5 under L4
    def edit(d):
        _contacts(d)[4]["position_mm"] = [-100, -150, 50]
    code, _, err = run(["static", write_config(tmp_path, variant(pocket_dict, edit)), "--no-plots",
                        "-o", tmp_path / "s.h5"], capsys)
    assert code == 2 and "rotation about the axis" in err
    assert not (tmp_path / "s.h5").exists()


def test_bad_options_exit_2(tmp_path, capsys):
    assert run(["static", POCKET, "--pass", "481", "--no-plots"], capsys)[0] == 2
    assert run(["static", POCKET, "--clamp-forces", "1,2,3", "--no-plots"], capsys)[0] == 2
    assert run(["static", tmp_path / "missing.yaml"], capsys)[0] == 2
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("workpiece: [unclosed\n")
    code, _, err = run(["static", bad_yaml], capsys)
    assert code == 2 and "not valid YAML" in err


def test_static_writes_shared_layout(tmp_path, capsys):
    out = tmp_path / "static.h5"
    code, text, _ = run(["static", POCKET, "--pass", "first", "--clamp-forces", "6830,4330", "-o", out], capsys)
    assert code == 0 and "C1" in text and "6830.0" in text
    assert out.exists() and out.with_suffix(".png").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporaries left
    with h5py.File(out) as f:
        for key in ("clampopt_version", "command", "config_yaml", "config_sha256", "created_utc", "pass_index",
                    "schema_version"):
            assert key in f.attrs
        assert f.attrs["config_yaml"] == POCKET.read_text()
        expected = {
            "contacts": ["names", "position_m", "normal", "frame"],
            "workpiece": ["mass_kg", "center_of_mass_m", "inertia_kg_m2", "removed_volume_fraction"],
            "static": ["clamp_forces_n", "normal_force_n", "tangential_force_n", "normal_approach_m",
                       "tangential_deformation_m", "stiffness_n_per_m", "complementary_energy_j",
                       "yield_utilization", "friction_utilization", "equilibrium_residual"],
        }
        for group, names in expected.items():
            for name in names:
                assert "units" in f[group][name].attrs, f"{group}/{name}"
        def all_have_units(name, obj):
            if isinstance(obj, h5py.Dataset):
                assert "units" in obj.attrs, name
        f.visititems(all_have_units)
        assert f["static/normal_force_n"].shape == (8,)
        assert f["static/stiffness_n_per_m"].shape == (8, 3)
        assert f["contacts/frame"].shape == (8, 3, 3)
        assert f["workpiece/mass_kg"][()] == pytest.approx(72.9)


def test_last_pass_is_lighter(tmp_path, capsys):
    out = tmp_path / "last.h5"
    assert run(["static", POCKET, "--pass", "last", "--no-plots", "-o", out], capsys)[0] == 0
    # before the last pass: the block less the pocket (200 x 200 x 150 mm) plus its last
    # stripe (x -100..100, y -100..-87.5, z 0..5 mm), composite centre of mass by hand
    rho = 2700.0
    m_pocket, m_stripe = rho * 0.2 * 0.2 * 0.15, rho * 0.2 * 0.0125 * 0.005
    mass = rho * 0.3**3 - m_pocket + m_stripe
    com = (-m_pocket * np.array([0, 0, 0.075]) + m_stripe * np.array([0, -0.09375, 0.0025])) / mass
    with h5py.File(out) as f:
        assert f["workpiece/mass_kg"][()] == pytest.approx(mass, rel=1e-12)
        assert f["workpiece/center_of_mass_m"][()] == pytest.approx(com, abs=1e-12)
        assert f.attrs["pass_index"] == 480
