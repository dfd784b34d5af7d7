"""Forced vibration: steady state against time domain, step convergence, quasi-static
limit (docs/model.md Section 6)."""

import h5py
import numpy as np
import pytest

from clampopt.cli import main
from clampopt.io.config import modified
from clampopt.model.response import (pass_dynamics, pass_setup, static_along_pass, static_residual, steady_response,
                               time_domain)

from .conftest import POCKET

FIRST = [6830.0, 4330.0]


@pytest.fixture(scope="module")
def first(pocket):
    setup = pass_setup(pocket, 1, spacing_m=0.1)  # three positions
    dyn = pass_dynamics(pocket, setup, FIRST)
    return setup, dyn, steady_response(setup, dyn)


def last_revolution(td, setup, revs):
    n = len(setup.time_s)
    per = revs * n
    out = []
    for p in range(setup.n_positions):
        out.append(td.contact_displacement_m[(p + 1) * per - n:(p + 1) * per])
    return np.stack(out)


def test_time_domain_converges_to_steady_state(pocket, first):
    setup, dyn, ss = first
    revs = 12
    td = time_domain(pocket, setup, dyn, revolutions_per_position=revs)
    # each dwell is a whole number of revolutions, so its last revolution starts at phase 0
    got = last_revolution(td, setup, revs)
    peak = np.abs(ss.contact_displacement_m).max()
    assert np.abs(got - ss.contact_displacement_m).max() < 0.01 * peak


def test_halving_the_step_changes_peak_by_under_1_percent(pocket, first):
    setup, dyn, _ = first
    peaks = []
    for n_s in (64, 128):
        td = time_domain(pocket, setup, dyn, steps_per_tooth=n_s, revolutions_per_position=6)
        peaks.append(np.abs(td.contact_displacement_m).max())
    assert peaks[1] == pytest.approx(peaks[0], rel=0.01)


def test_quasi_static_limit(pocket):
    """Far below the first fixture mode the steady response is K^-1 F(t) at each instant.
    Slotting without edge forces gives a continuous force (no Gibbs ringing in the check)."""
    case = modified(pocket, {"cutting": {"spindle_speed_rpm": 10.0, "radial_depth_mm": 25.4, "feed_rate_mm_per_s": 0.4},
                              "cutting_coefficients": {"tangential_edge_n_per_mm": 0.0, "radial_edge_n_per_mm": 0.0}})
    setup = pass_setup(case, 1, spacing_m=0.2, steps_per_tooth=256, harmonics=128)
    dyn = pass_dynamics(case, setup, FIRST)
    ss = steady_response(setup, dyn)
    q_static = np.linalg.solve(dyn.stiffness_matrix[0], setup.generalized_force[0].T).T  # (n_t, 6)
    d_static = (q_static @ setup.wrench[0]).reshape(len(setup.time_s), -1, 3)
    peak = np.abs(d_static).max()
    assert np.abs(ss.contact_displacement_m[0] - d_static).max() < 0.01 * peak


def test_interpolated_preloads_match_exact_static_solves(pocket):
    setup = pass_setup(pocket, 1)
    approx = static_along_pass(setup, FIRST)
    exact = static_along_pass(setup, FIRST, exact=True)
    assert approx.normal_force_n == pytest.approx(exact.normal_force_n, rel=1e-4)
    assert approx.stiffness_n_per_m == pytest.approx(exact.stiffness_n_per_m, rel=1e-4)
    res = static_residual(setup, approx)
    # the weight changes by < 0.1 % over a pass; its moment arm not quite linearly
    assert np.abs(res[:, :3]).max() < 1e-9 * 7000
    assert np.abs(res[:, 3:]).max() < 1e-5 * 7000 * 0.15
    assert np.abs(static_residual(setup, exact)).max() < 1e-8


def test_contact_forces_are_static_plus_spring_response(pocket, first):
    setup, dyn, ss = first
    k = dyn.contact_stiffness_n_per_m[0]
    p0 = dyn.static.normal_force_n[0]
    assert ss.contact_force_n[0, :, :, 2] == pytest.approx(p0 - k[:, 2] * ss.contact_displacement_m[0, :, :, 2])
    # the mean generalised force is balanced by the spring forces of the mean displacement
    mean_q = ss.displacement[0].mean(axis=0)
    assert dyn.stiffness_matrix[0] @ mean_q == pytest.approx(setup.generalized_force[0].mean(axis=0), rel=1e-6,
                                                              abs=1e-6)


def test_simulate_cli_writes_layout(tmp_path, capsys):
    out = tmp_path / "sim.h5"
    assert main(["simulate", str(POCKET), "--pass", "first", "--clamp-forces", "6830,4330", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "peak cutting force" in text
    with h5py.File(out) as f:
        n_pos = f["simulate/tool_position_m"].shape[0]
        n_t = f["simulate/time_s"].shape[0]
        # the 200 mm pass sampled every 10 mm, both ends included; 64 steps x 4 teeth a revolution
        assert n_pos == 21 and f["simulate/tool_position_m"].shape == (n_pos, 3)
        assert n_t == 256
        assert f["simulate/tool_position_m"][:, 0] == pytest.approx(np.linspace(-0.1, 0.1, 21), abs=1e-12)
        assert f["simulate/cutting_force_n"].shape == (n_pos, n_t, 3)
        assert f["simulate/contact_displacement_m"].shape == (n_pos, n_t, 8, 3)
        assert f["simulate/contact_force_n"].shape == (n_pos, n_t, 8, 3)
        assert f["simulate/tooth_frequency_hz"][()] == pytest.approx(166.6667, rel=1e-5)
        assert f["simulate/contact_displacement_m"].attrs["units"] == "m"
    assert (tmp_path / "sim_cutting_force.png").exists() and (tmp_path / "sim_contact_motion.png").exists()
    assert not (tmp_path / "cutting_force.png").exists()  # -o names the plots too (one rule, plot_path)


def test_flexible_time_domain_converges_to_flexible_steady_state(pocket):
    """The flexible workpiece through its lowest modes: both routes agree (like for like:
    the time domain has no static correction, so neither has the steady state here)."""
    from clampopt.fe.response import flexible_pass_model, flexible_steady_response

    setup = pass_setup(pocket, 1, spacing_m=0.1)
    dyn = pass_dynamics(pocket, setup, FIRST)
    model = flexible_pass_model(pocket, setup, FIRST, n_modes=8, element_size_m=0.05, patch_half_size_m=0.01)
    ss = flexible_steady_response(setup, model, static_correction="none")
    revs = 12
    td = time_domain(pocket, setup, dyn, revolutions_per_position=revs, flexible=model)
    dynamic = ss.contact_displacement_m
    got = last_revolution(td, setup, revs)
    assert np.abs(got - dynamic).max() < 0.01 * np.abs(dynamic).max()
