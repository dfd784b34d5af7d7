"""Cutting coefficients from measured mean forces (issue 25 item 3, docs/measured.md): the
regression against the time average of the instantaneous force (a second method), the
coverage of its confidence intervals, the example file, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from clampopt.cli import main
from clampopt.frf.synthetic import EXAMPLE_COEFFICIENTS, EXAMPLE_SLOT, dynamometer_forces, write_forces
from clampopt.io.config import modified
from clampopt.study.coefficients import NAMES, fit_coefficients, read_forces, trial_cut

from .conftest import ROOT

FEEDS = (0.05, 0.1, 0.15, 0.2, 0.25)


def _cut(radial_depth_mm=None, down=True):
    return trial_cut(4, 25.0, 3.0, radial_depth_mm, down)


@pytest.mark.parametrize("radial_mm,down", [(None, True), (10.0, True), (6.0, False)])
def test_noise_free_forces_give_the_coefficients_back(tmp_path, radial_mm, down):
    """Mean forces as the time average of the instantaneous force over a tooth period (72 000
    angles) against the regression's closed-form integrals: the six coefficients to 1e-4 (the
    average's own error at the force's jumps, O(1/angles)), in a slot and at partial
    immersion, down and up milling."""
    rows = dynamometer_forces(EXAMPLE_COEFFICIENTS, feeds_mm=FEEDS, noise_n=0.0, radial_depth_mm=radial_mm,
                              down=down, angles=72000, **EXAMPLE_SLOT)
    write_forces(tmp_path / "f.csv", rows)
    fit = fit_coefficients(read_forces(tmp_path / "f.csv"), _cut(radial_depth_mm=radial_mm, down=down))
    for k in NAMES:
        assert fit.values[k] == pytest.approx(EXAMPLE_COEFFICIENTS[k], rel=1e-4, abs=1.0), k
    assert min(fit.r_squared.values()) > 0.999999


def test_the_confidence_intervals_cover_the_true_coefficients(tmp_path):
    """5 N of dynamometer noise, 40 repeated experiments: each coefficient's 95 % interval
    holds its true value in at least 85 % of them (binomial: 95 % expected, 85 % is 3 sigma
    below), and all six in the shipped example."""
    hits = {k: 0 for k in NAMES}
    for seed in range(40):
        rows = dynamometer_forces(EXAMPLE_COEFFICIENTS, feeds_mm=FEEDS, seed=seed, **EXAMPLE_SLOT)
        write_forces(tmp_path / "f.csv", rows)
        fit = fit_coefficients(read_forces(tmp_path / "f.csv"), _cut())
        for k in NAMES:
            hits[k] += abs(fit.values[k] - EXAMPLE_COEFFICIENTS[k]) <= fit.half_width_95[k]
    assert min(hits.values()) >= 34, hits
    shipped = fit_coefficients(read_forces(ROOT / "configs" / "measured" / "slot-forces.csv"), _cut())
    for k in NAMES:
        assert abs(shipped.values[k] - EXAMPLE_COEFFICIENTS[k]) <= shipped.half_width_95[k], k


def test_fit_coefficients_writes_a_configuration_snippet(tmp_path, capsys, pocket):
    """The snippet's ``cutting_coefficients`` and ``uncertainty`` load into a configuration."""
    out = tmp_path / "c.yaml"
    assert main(["fit-coefficients", str(ROOT / "configs" / "measured" / "slot-forces.csv"), "--flutes", "4",
                 "--diameter-mm", "25", "--axial-depth-mm", "3", "-o", str(out)]) == 0
    assert "R^2 x" in capsys.readouterr().out
    snip = yaml.safe_load(out.read_text())
    case = modified(pocket, {"cutting_coefficients": snip["cutting_coefficients"]})
    assert case.cutting.k_tc_pa == pytest.approx(snip["cutting_coefficients"]["tangential_cutting_n_per_mm2"] * 1e6)
    assert 0 < snip["uncertainty"]["cutting_coefficients"] < 0.2
    assert out.with_suffix(".png").stat().st_size > 5_000


def test_forces_of_the_wrong_sign_are_refused(tmp_path, capsys):
    """Forces read under the workpiece (minus those on the tool) give a negative tangential
    coefficient: exit 2 with the sign convention, not a snippet that will not load."""
    rows = dynamometer_forces(EXAMPLE_COEFFICIENTS, feeds_mm=FEEDS, **EXAMPLE_SLOT)
    rows[:, 1:] *= -1
    write_forces(tmp_path / "f.csv", rows)
    assert main(["fit-coefficients", str(tmp_path / "f.csv"), "--flutes", "4", "--diameter-mm", "25",
                 "--axial-depth-mm", "3", "--no-plots", "-o", str(tmp_path / "o.yaml")]) == 2
    assert "below zero: are the forces those on the tool" in capsys.readouterr().err


@pytest.mark.parametrize("text,expect", [
    ("feed_per_tooth_mm,fx_n,fy_n\n0.1,1,2\n0.2,2,3\n0.1,1,2\n", "2 distinct feed(s) per tooth: at least 3"),
    ("feed,fx,fy\n0.1,1,2\n", "need feed_per_tooth_mm, fx_n, fy_n"),
    ("feed_per_tooth_mm,fx_n,fy_n\n0.1,1,2\n0.2,x,3\n", "line 3"),
    ("feed_per_tooth_mm,fx_n,fy_n\n-0.1,1,2\n", "line 2: feed per tooth -0.1 mm: positive"),
])
def test_bad_force_tables_are_exit_2(tmp_path, capsys, text, expect):
    (tmp_path / "f.csv").write_text(text)
    assert main(["fit-coefficients", str(tmp_path / "f.csv"), "--flutes", "4", "--diameter-mm", "25",
                 "--axial-depth-mm", "3", "--no-plots", "-o", str(tmp_path / "o.yaml")]) == 2
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err
