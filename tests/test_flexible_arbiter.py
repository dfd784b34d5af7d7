"""The nonlinear arbiter on the flexible workpiece (clampopt.checks.nonlinear_flexible,
docs/model.md 7.5): the compiled mode-acceleration step against its numpy twin, the rigid
limit against the rigid arbiter, the small-vibration limit against the fast checks' linear
steady state (a second method), the split at the cut-off against integrating every mode,
and the commands that now decide on it. On the coarse flexible pocket (50 mm elements)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

import clampopt.checks.nonlinear as nl
import clampopt.checks.nonlinear_flexible as nf
from clampopt.checks.regeneration import regen_system
from clampopt.cli import main
from clampopt.fe.decision import engaged_points, flexible_pass_setup, rigid_laws_case
from clampopt.io.config import modified
from clampopt.kernels.nonlinear import NonlinearStepping, integrate_contact_nonlinear
from clampopt.kernels.nonlinear_reference import integrate_contact_nonlinear_reference
from clampopt.model.response import pass_dynamics, pass_setup, point_map, steady_response
from clampopt.model.statics import solve_static

from .conftest import COARSE_FLEXIBLE

FORCES = np.array([7845.0, 15316.0])


@pytest.fixture(scope="module")
def setup(flex_setup):
    return flex_setup  # the coarse flexible pocket (tests/conftest.py)


def _with_modulus(case, factor):
    mat = case.material
    stiffer = dataclasses.replace(mat, youngs_modulus_pa=mat.youngs_modulus_pa * factor)
    return dataclasses.replace(case, material=stiffer)


@pytest.mark.parametrize("regenerative", [False, True])
def test_mode_acceleration_kernel_matches_its_numpy_twin(flex, setup, regenerative):
    """800 steps of the compiled loop with the flexible terms against the numpy reference
    (the remainder, the quasi-static modes from the step before, the cut in the modes): the
    same histories to round-off."""
    p = 0
    static = solve_static(setup.problems[p], FORCES)
    arb = nf.modal_arbiter(flex, setup, p, static)
    spr, dt = nl._time_step_s(flex, setup, arb.omega_max_rad_per_s, None, 0.1, None, per_tooth=True)
    mode = nl._TANGENTIAL_MODE["elastic"]
    cp = nl._contact_params(flex, setup.problems[p].laws, static, static.stiffness_n_per_m, FORCES, mode, "locked")
    st0 = nl._initial_tangential_state(static, cp.k_pre, "elastic")
    x0, p0 = nl._static_forces(cp, st0)
    rg = regen_system(flex, setup, p, spr, dt) if regenerative else None
    system, fx, rg = arb.kernel_terms(dt, "elastic", nl._load_table(setup, p, spr) * 30.0, x0, rg)
    stepping = NonlinearStepping(800, spr, 100, 1, dt)
    out = integrate_contact_nonlinear(system, stepping, cp, st0, p0, rg, fx)
    ref = integrate_contact_nonlinear_reference(system, stepping, cp, st0, rg, fx)
    assert np.abs(ref[1][:, :, 2] - static.normal_force_n).max() > 1.0  # the cut moves the contacts
    np.testing.assert_allclose(out[0], ref[0], rtol=0, atol=1e-12 * np.abs(ref[0]).max())
    np.testing.assert_allclose(out[1], ref[1], rtol=0, atol=1e-9 * np.abs(ref[1]).max())
    if regenerative:
        np.testing.assert_allclose(out[10], ref[2], rtol=0, atol=1e-12 * np.abs(ref[2]).max())


def test_rigid_limit_is_the_rigid_arbiter(flex):
    """Young's modulus x 1e4: the flexible arbiter tends to the rigid one on the same contact
    laws (k_w = inf) with the cutting force at the same point, kinematic and regenerative:
    min / max P within 1e-4 of the static force (measured 1.1e-5 / 2.2e-5), the drift per
    revolution within 0.1 % (both drift at these forces: 4.47e-7 m), the regenerative growth
    factor within 1e-5. At the real modulus they differ by about 12 % (the test can fail)."""
    rigid_case = rigid_laws_case(modified(flex, {"workpiece": {"model": "rigid"}}))
    rs = pass_setup(rigid_case, 1)
    pts = engaged_points(rigid_case, rs)
    arms = pts - np.array([m.center_of_mass_m for m in rs.masses])
    gen = np.einsum("pij,pti->ptj", point_map(arms), rs.position_force_n)
    rs = dataclasses.replace(rs, tool_position_m=pts, generalized_force=gen)
    for regenerative in (False, True):
        ref = nl.simulate_nonlinear(rigid_case, rs, 0, FORCES, regenerative=regenerative)
        scale = np.maximum(ref.static_normal_force_n, 1.0)
        for factor, close in ((1e4, True), (1.0, False)):
            case = _with_modulus(flex, factor)
            r = nl.simulate_nonlinear(case, flexible_pass_setup(case, 1), 0, FORCES, regenerative=regenerative)
            dev = max((np.abs(r.min_normal_force_n - ref.min_normal_force_n) / scale).max(),
                      (np.abs(r.max_normal_force_n - ref.max_normal_force_n) / scale).max())
            if not close:
                assert dev > 0.05
                continue
            assert dev <= 1e-4
            assert r.max_drift_per_rev_m == pytest.approx(ref.max_drift_per_rev_m, rel=1e-3)
            assert r.stable == ref.stable
            if regenerative:
                assert r.regeneration.growth_per_tooth == pytest.approx(ref.regeneration.growth_per_tooth, abs=1e-5)


def test_small_vibration_matches_the_fast_checks_linear_steady_state(flex, setup):
    """Friction unlimited, 1 % of the cutting force, the kinematic drive: nothing slips or
    separates, nothing drifts, and the dynamic contact forces of the last revolution follow
    the fast checks' harmonic response on the reduced workpiece (every mode, strain-energy
    damping) within 1 % (measured 0.41 % normal, 0.34 % tangential: the Hertz nonlinearity at
    1 % load, the time step and the quasi-static modes)."""
    dyn = pass_dynamics(flex, setup, FORCES)
    ss = steady_response(setup, dyn)
    sol = dyn.static.first
    laws = setup.problems[0].laws
    sticky = dataclasses.replace(laws, friction_coefficient=np.full_like(laws.friction_coefficient, 1e6))
    s2 = dataclasses.replace(setup, problems=tuple(dataclasses.replace(p, laws=sticky) for p in setup.problems))
    n_t = len(setup.time_s)
    scale = 0.01
    r = nl.simulate_nonlinear(flex, s2, 0, FORCES, load_scale=scale, static=sol, regenerative=False)
    assert np.all(r.slip_per_revolution_history_m == 0.0) and r.separation_events_total.sum() == 0
    assert r.max_drift_per_rev_m < 1e-15
    lin_p = ss.contact_force_n[0, :, :, 2] - sol.normal_force_n
    lin_q = ss.contact_force_n[0, :, :, :2] - sol.tangential_force_n
    nl_p = (r.normal_force_n[-n_t:] - sol.normal_force_n) / scale
    nl_q = (r.tangential_force_n[-n_t:] - sol.tangential_force_n) / scale
    shifts = [np.abs(np.roll(nl_p, s, axis=0) - lin_p).max() for s in range(-3, 4)]
    assert int(np.argmin(shifts)) == 3  # in phase
    assert np.abs(nl_p - lin_p).max() <= 0.01 * np.abs(lin_p).max()
    assert np.abs(nl_q - lin_q).max() <= 0.01 * np.abs(lin_q).max()


@pytest.mark.slow
def test_quasi_static_modes_converge_to_integrating_every_mode(flex, setup, monkeypatch):
    """The split at the cut-off against the same arbiter with every mode integrated (no
    quasi-static part, the step of the highest mode): min and max P within 2 % of the static
    force at the default cut-off, kinematic and regenerative (measured 1.3 % and 1.2 %; the
    regenerative every-mode run itself moves by 1.2 % at a 7 % shorter step, the delay's
    discretisation, the kinematic one by 0.02 %)."""
    for regenerative in (False, True):
        split = nl.simulate_nonlinear(flex, setup, 0, FORCES, revolutions=10, regenerative=regenerative)
        monkeypatch.setattr(nf, "CUTOFF_FACTOR", np.inf)
        every = nl.simulate_nonlinear(flex, setup, 0, FORCES, revolutions=10, regenerative=regenerative)
        monkeypatch.undo()
        assert every.dt_s < split.dt_s  # the highest mode sets the step
        scale = np.maximum(every.static_normal_force_n, 1.0)
        dev = max((np.abs(split.min_normal_force_n - every.min_normal_force_n) / scale).max(),
                  (np.abs(split.max_normal_force_n - every.max_normal_force_n) / scale).max())
        assert dev <= 0.02, (regenerative, dev)
        assert split.stable == every.stable


def test_stability_certifies_on_the_flexible_workpiece(tmp_path, pocket_dict, flex, setup, capsys):
    """`stability --criterion nonlinear` on the flexible workpiece: the arbiter on the reduced
    workpiece at every sampled position decides (exit 0 exactly when every position holds,
    3 otherwise), where it used to be refused."""
    d = yaml.safe_load(yaml.safe_dump(pocket_dict))
    d["workpiece"]["model"] = "flexible"
    d["analysis"].update(COARSE_FLEXIBLE["analysis"])
    cfg = tmp_path / "flex.yaml"
    cfg.write_text(yaml.safe_dump(d))
    forces = FORCES * 1.5
    direct = nl.simulate_pass_nonlinear(flex, setup, forces)
    code = main(["stability", str(cfg), "--criterion", "nonlinear", "--clamp-forces",
                 ",".join(f"{v:g}" for v in forces), "--no-plots", "-o", str(tmp_path / "s.h5")])
    out = capsys.readouterr().out
    assert code == (0 if direct.stable and not any(r.regeneration.chatters for r in direct.results) else 3), out
    assert "nonlinear" in out


def test_margins_and_scenarios_check_the_flexible_workpiece(flex):
    """The margins' brackets and the robust scenarios run the deciding check on the
    configuration's workpiece model: on the flexible one its reduced set-up, not the rigid
    body's (which answered the thin wall's margins before this was fixed)."""
    from clampopt.model.uncertainty import Scenario
    from clampopt.study.robust import DecidingCheck

    for certified, criterion in ((True, "nonlinear"), (False, "liftoff-restraint")):
        chk = DecidingCheck(flex, 1, criterion, certified)._check(Scenario(cutting_factor=1.1))
        assert chk.setup.flexible
