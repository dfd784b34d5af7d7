"""Nonlinear time-domain check, the arbiter (docs/model.md Section 7, check 4): rest state,
Coulomb sliding block, small-vibration limit against the linear steady state, step size."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from clampopt.model.contact_laws import build_contact_laws
from clampopt.model.dynamics import mass_matrix
from clampopt.model.fixture import Fixture, contact_frames, wrench_matrix
from clampopt.model.geometry import MassProperties
from clampopt.checks.nonlinear import simulate_nonlinear, simulate_pass_nonlinear
from clampopt.model.response import pass_dynamics, pass_setup, steady_response
from clampopt.model.statics import solve_static, static_problem

PAPER = [6830.0, 4330.0]  # the paper's first-pass optimum
HELD = [2008.0, 9595.0]  # forces where the linear checks (lift-off, restraint) hold


@pytest.fixture(scope="module")
def first(pocket):
    setup = pass_setup(pocket, 1, spacing_m=0.1)  # three positions
    return setup


# --------------------------------------------------------------------------- rest state


def test_no_cutting_load_stays_at_the_static_state(pocket, first):
    sol = solve_static(first.problems[0], PAPER)
    for kwargs in ({"constant_load": np.zeros(6)}, {"load_scale": 0.0}):
        r = simulate_nonlinear(pocket, first, 0, PAPER, revolutions=3, **kwargs)
        assert np.abs(r.normal_force_n - sol.normal_force_n).max() <= 1e-6 * np.abs(sol.normal_force_n).max()
        assert np.abs(r.tangential_force_n - sol.tangential_force_n).max() <= 1e-6 * np.abs(sol.normal_force_n).max()
        assert np.all(r.slip_per_revolution_history_m == 0.0)
        assert np.abs(r.displacement).max() < 1e-15
        assert r.stable and not r.separated
        # the static state balances the weight: what the force routine evaluates at q = 0
        # differs from it only by round-off
        assert np.abs(r.initial_residual_n).max() < 1e-8 * 7000


# --------------------------------------------------------------------------- sliding block


def block_on_three_locators(case, clamp_force_n: float):
    """A 20 kg block (300 x 300 x 100 mm) on three base locators (normal +z) at z = -50 mm,
    held down by one clamp on the top face above the centre of mass; the pocket's contact
    laws. Returns (study, setup) with one position and no cutting force."""
    L, h = 0.1, 0.05
    pos = np.array([[-L, -L, -h], [-L, L, -h], [L, 0.0, -h], [0.0, 0.0, h]])
    normals = np.array([[0, 0, 1.0]] * 3 + [[0, 0, -1.0]])
    n = 4
    mat = case.spec.workpiece.material
    el = case.spec.fixture.elements["standard"]
    fm = case.spec.fixture.material
    laws = build_contact_laws(
        workpiece_modulus_pa=mat.youngs_modulus_gpa * 1e9, workpiece_poisson=mat.poisson_ratio,
        workpiece_yield_pa=mat.yield_strength_mpa * 1e6, surface_radius_m=np.full(n, np.inf),
        element_modulus_pa=np.full(n, fm.youngs_modulus_gpa * 1e9), element_poisson=np.full(n, fm.poisson_ratio),
        tip_radius_m=np.full(n, el.tip_radius_mm * 1e-3), element_diameter_m=np.full(n, 2 * el.body_radius_mm * 1e-3),
        element_length_m=np.full(n, el.length_mm * 1e-3), workpiece_stiffness_n_per_m=np.full((n, 3), 5.9e7),
        friction_coefficient=np.full(n, 0.35))
    fx = Fixture(("B1", "B2", "B3", "C"), 3, pos, normals, contact_frames(normals), laws,
                 np.array([clamp_force_n]), False, 0.0)
    m, (a, b, c) = 20.0, (0.3, 0.3, 0.1)
    mp = MassProperties(m, np.zeros(3), np.diag([m / 12 * (b * b + c * c), m / 12 * (a * a + c * c),
                                                 m / 12 * (a * a + b * b)]), 0.0)
    base = pass_setup(case, 1, spacing_m=1.0)
    setup = replace(base, fronts_m=base.fronts_m[:1], tool_position_m=base.tool_position_m[:1], masses=(mp,),
                    mass_matrix=mass_matrix(mp)[None], wrench=wrench_matrix(pos, fx.frames, np.zeros(3))[None],
                    problems=(static_problem(fx, mp, case.gravity_m_per_s2),),
                    generalized_force=np.zeros((1,) + base.generalized_force.shape[1:]),
                    force_harmonics=np.zeros_like(base.force_harmonics[:1]))
    return replace(case, fixture=fx), setup


def test_load_within_friction_limit_settles_without_drift(pocket):
    fc = 500.0
    case, setup = block_on_three_locators(pocket, fc)
    m, g, mu = 20.0, pocket.gravity_m_per_s2, 0.35
    limit = mu * (m * g + 2 * fc)  # every contact on its cone, sum P = m g + 2 F_c
    load = np.array([0.3 * limit, 0, 0, 0, 0, 0])
    r = simulate_nonlinear(case, setup, 0, [fc], revolutions=10, constant_load=load)
    assert r.stable
    assert np.all(r.slip_per_revolution_history_m == 0.0)
    assert r.max_drift_per_rev_m < 1e-12
    # the settled position is the static deflection of the contact springs (K^-1 F to
    # the Hertz and Mindlin nonlinearity over the load)
    sol = solve_static(setup.problems[0], [fc])
    w = setup.wrench[0]
    q_lin = np.linalg.solve((w * sol.stiffness_n_per_m.ravel()) @ w.T, load)
    q_end = r.mean_position[-1]
    assert q_end[0] == pytest.approx(q_lin[0], rel=0.01)  # along the load
    assert q_end[4] == pytest.approx(q_lin[4], rel=0.03)  # pitch from the friction couple


@pytest.mark.parametrize("factor", [1.2, 1.5])
def test_load_beyond_friction_limit_slides_at_the_coulomb_rate(pocket, factor):
    """Every contact slides: m a = F - mu sum P, with sum P = m g + 2 F_c (the base carries
    weight and clamp, the clamp presses with F_c) under a force-controlled clamp."""
    fc = 500.0
    case, setup = block_on_three_locators(pocket, fc)
    m, g, mu = 20.0, pocket.gravity_m_per_s2, 0.35
    force = factor * mu * (m * g + 2 * fc)
    expected = (force - mu * (m * g + 2 * fc)) / m
    r = simulate_nonlinear(case, setup, 0, [fc], revolutions=10, constant_load=[force, 0, 0, 0, 0, 0],
                           clamp_model="force")
    rev = 2 * np.pi / setup.spindle_omega_rad_per_s
    acc = np.diff(r.mean_position[:, 0], 2) / rev**2
    assert acc[-5:] == pytest.approx(expected, rel=1e-4)
    # the drift per revolution is the mean-position change over the last revolutions
    w = r.drift_window
    assert r.drift_per_rev_m[0] == pytest.approx((r.mean_position[-1, 0] - r.mean_position[-1 - w, 0]) / w)
    assert not r.stable and r.drifting and not r.separated
    # a locked clamp: the same balance with the clamp force the simulation ends with
    locked = simulate_nonlinear(case, setup, 0, [fc], revolutions=10, constant_load=[force, 0, 0, 0, 0, 0])
    p_clamp = locked.normal_force_n[-1, 3]
    acc_locked = np.diff(locked.mean_position[:, 0], 2)[-1] / rev**2
    assert acc_locked == pytest.approx((force - mu * (m * g + 2 * p_clamp)) / m, rel=1e-3)


# --------------------------------------------------------------------------- small vibration


@pytest.fixture(scope="module")
def linear_first(pocket, first):
    dyn = pass_dynamics(pocket, first, PAPER)
    ss = steady_response(first, dyn)
    return dyn, ss


def test_small_vibration_without_slip_matches_the_linear_steady_state(pocket, first, linear_first):
    """Friction made unlimited in the simulation (static state as solved with mu = 0.35):
    nothing slips or separates and the contact forces follow the linear response."""
    dyn, ss = linear_first
    sol = dyn.static.first
    laws = first.problems[0].laws
    sticky = replace(laws, friction_coefficient=np.full_like(laws.friction_coefficient, 1e6))
    setup = replace(first, problems=tuple(replace(p, laws=sticky) for p in first.problems))
    n_t = len(first.time_s)
    lin_p = ss.contact_force_n[0, :, :, 2] - sol.normal_force_n
    lin_q = ss.contact_force_n[0, :, :, :2] - sol.tangential_force_n
    scale = 0.01
    errors = {}
    for model in ("elastic", "preload", "secant", "incremental"):
        # the kinematic drive, as the linear steady state (the regenerative one is tested in test_chatter_decides)
        r = simulate_nonlinear(pocket, setup, 0, PAPER, load_scale=scale, static=sol, tangential_model=model,
                               regenerative=False)
        assert np.all(r.slip_per_revolution_history_m == 0.0) and r.separation_events_total.sum() == 0
        if model == "incremental":
            # the hypo-elastic rate form ratchets without any slip (why it is not the default)
            assert r.max_drift_per_rev_m > 1e-10
            continue
        assert r.max_drift_per_rev_m < 1e-15  # a sticking workpiece cannot drift
        assert r.time_s[-n_t] == pytest.approx((r.revolutions - 1) * 2 * np.pi / first.spindle_omega_rad_per_s)
        nl_p = (r.normal_force_n[-n_t:] - sol.normal_force_n) / scale
        nl_q = (r.tangential_force_n[-n_t:] - sol.tangential_force_n) / scale
        # the last revolution starts at phase 0: the best circular shift is none
        shifts = [np.abs(np.roll(nl_p, s, axis=0) - lin_p).max() for s in range(-3, 4)]
        assert int(np.argmin(shifts)) == 3
        errors[model] = (np.abs(nl_p - lin_p).max() / np.abs(lin_p).max(),
                         np.abs(nl_q - lin_q).max() / np.abs(lin_q).max())
    # the elastic law (default) and k_t at the preload linearise to the linear model:
    # agreement to the Hertz nonlinearity at 1 % load and the time step
    for model in ("elastic", "preload"):
        assert errors[model][0] < 0.005 and errors[model][1] < 0.005
    # the secant law adds the first-order coupling (dk_t/dP) e dP the linear model omits
    assert errors["secant"][0] < 0.02 and errors["secant"][1] < 0.04


def test_small_vibration_with_friction_matches_the_linear_oscillation(pocket, first, linear_first):
    """With mu = 0.35 the contacts that the static solution leaves on their friction cone
    slip during the entry ramp (shakedown) and then stick: the oscillation about the
    settled mean follows the linear response (within 1 %, measured 0.34 %), driven as the
    linear model is, by the kinematic force (the regenerative cut adds the tool's modes:
    1.6-2.8 %, not converging with the step)."""
    dyn, ss = linear_first
    scale = 0.01
    r = simulate_nonlinear(pocket, first, 0, PAPER, load_scale=scale, regenerative=False)
    assert r.slip_per_rev_m.max() < 1e-9  # after the transient (vs ~1e-4 m/rev at full load)
    assert r.separation_events_total.sum() == 0 and r.stable
    n_t = len(first.time_s)
    lin = ss.contact_force_n[0, :, :, 2]
    nl = r.normal_force_n[-n_t:] / scale
    dev = lambda x: x - x.mean(axis=0)  # noqa: E731
    assert np.abs(dev(nl) - dev(lin)).max() < 0.01 * np.abs(dev(lin)).max()


# --------------------------------------------------------------------------- the example


def test_step_halving_and_the_examples_verdicts(pocket, first):
    """Halving the step changes the minimum normal force and the drift by under 2 %. At the
    paper's forces the block ratchets (docs/model.md Section 11); at HELD it stops drifting but L2
    still separates at every tooth."""
    paper = simulate_nonlinear(pocket, first, 0, PAPER, check_convergence=True)
    conv = paper.convergence
    assert conv["min_normal_force_rel_change"] < 0.02
    assert conv["drift_change_m_per_rev"] < 0.02 * paper.max_drift_per_rev_m
    assert paper.drifting and paper.max_drift_per_rev_m > 1e-5 and not paper.stable
    assert paper.separated_contacts[paper.names.index("L2")]

    held = simulate_nonlinear(pocket, first, 0, HELD, check_convergence=True)
    conv = held.convergence
    assert conv["min_normal_force_rel_change"] < 0.02
    assert held.max_drift_per_rev_m < 1e-9 and conv["max_drift_per_rev_m_half_dt"] < 1e-9
    assert held.separation_events[held.names.index("L2")] > 0 and not held.stable


def test_pass_loop_collects_positions(pocket, first):
    res = simulate_pass_nonlinear(pocket, first, HELD, positions=[0, 2], revolutions=8)
    n_c = pocket.fixture.n_contacts
    assert res.min_normal_force_n.shape == (2, n_c) and res.slip_per_rev_m.shape == (2, n_c)
    assert res.drift_per_rev_m.shape == (2, 3) and res.stable_at.shape == (2,)
    one = simulate_nonlinear(pocket, first, 2, HELD, revolutions=8)
    assert res.min_normal_force_n[1] == pytest.approx(one.min_normal_force_n)
    assert res.stable == bool(np.all(res.stable_at))


def test_rejects_bad_arguments(pocket, first):
    with pytest.raises(ValueError, match="clamp_model"):
        simulate_nonlinear(pocket, first, 0, PAPER, revolutions=3, clamp_model="spring")
    with pytest.raises(ValueError, match="position_index"):
        simulate_nonlinear(pocket, first, 7, PAPER, revolutions=3)
    with pytest.raises(ValueError, match="too large"):
        simulate_nonlinear(pocket, first, 0, PAPER, revolutions=3, steps_per_tooth_or_dt=2e-3)


@pytest.mark.slow
def test_cli_nonlinear_and_verify(tmp_path, capsys):
    """simulate --nonlinear writes the verdict datasets; optimize --verify records them."""
    import h5py

    from clampopt.cli import main

    root = Path(__file__).resolve().parents[1]
    cfg = root / "configs" / "pocket.yaml"
    out = tmp_path / "sim.h5"
    assert main(["simulate", str(cfg), "--clamp-forces", "6830,4330", "--nonlinear", "-o", str(out)]) == 0
    with h5py.File(out) as f:
        g = f["simulate/nonlinear"]
        n_pos = f["simulate/tool_position_m"].shape[0]
        assert g["min_normal_force_n"].shape == (n_pos, 8)
        assert g["slip_per_rev_m"].shape == (n_pos, 8)
        assert g["drift_per_rev_m"].shape == (n_pos, 3)
        assert not g["stable"][()]  # the paper's forces separate L2 (docs/model.md Section 11)
    assert (tmp_path / "sim_nonlinear.png").exists()
    out2 = tmp_path / "opt.h5"
    code = main(["optimize", str(cfg), "--criterion", "liftoff-restraint", "--method", "pso", "--particles", "6",
                 "--max-iterations", "2", "--upper-bound-n", "12000", "--verify", "-o", str(out2), "--no-plots",
                 "--quiet"])
    # the linear checks find stable forces; the nonlinear check at every sampled position
    # rejects them (L2 separates, as at the fast optimum [2008, 9595] N,
    # test_step_halving_and_the_examples_verdicts): --verify makes that the exit status, 3
    assert code == 3
    assert "REJECTS the answer" in capsys.readouterr().err
    with h5py.File(out2) as f:
        assert f["optimize/stable"][()]
        assert not f["optimize/verify/stable"][()]
        assert f["optimize/verify/min_normal_force_n"].shape == (21, 8)


def test_refine_scales_the_optimum_until_the_nonlinear_check_holds(pocket):
    """The bisection returns a scale that holds, bracketed within 1 % by one that does not."""
    from clampopt.checks.refine import refine_nonlinear

    setup = pass_setup(pocket, 1, spacing_m=0.1)  # three positions keep the test short
    base = np.array([2008.0, 9595.0])  # the default-criterion optimum of pass 1
    ref = refine_nonlinear(pocket, setup, base, 64000.0)
    assert ref.stable and ref.scale > 1.0
    assert ref.clamp_forces_n == pytest.approx(ref.scale * base)
    below = simulate_pass_nonlinear(pocket, setup, ref.scale / 1.011 * base)
    assert not below.stable
