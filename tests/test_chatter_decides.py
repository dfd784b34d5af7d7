"""Chatter decides every criterion (docs/model.md Section 7, check 5) and the regenerative
arbiter (check 4 with the regenerative chip), tested against the full discretisation."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from clampopt.checks.chatter import critical_depth, cutting_point_system, milling_cut, monodromy_spectral_radius
from clampopt.checks.chatter.advice import dynamics_at
from clampopt.checks.chatter.deciding import PassChatter, radius_bound
from clampopt.checks.criteria import Checks, get_criterion
from clampopt.checks.nonlinear import simulate_nonlinear
from clampopt.checks.regeneration import growth_per_tooth, regen_system
from clampopt.checks.stability import PassEvaluator
from clampopt.cli import main
from clampopt.io.config import modified
from clampopt.kernels.nonlinear import NonlinearStepping, NonlinearSystem, TangentialState, ContactParams
from clampopt.kernels.nonlinear import integrate_contact_nonlinear
from clampopt.kernels.nonlinear_reference import integrate_contact_nonlinear_reference
from clampopt.runs.optimize import optimize_options, run_optimize

from .conftest import POCKET, variant, write_config

HELD = np.array([60000.0, 60000.0])  # clamp forces far from lift-off: the contacts stay in their linear range


# --------------------------------------------------------------------------- the bound (C1)


def test_norm_bound_is_an_upper_bound_and_converges_to_the_spectral_radius():
    """Gelfand: rho(A) <= ||A^k||^(1/k) for every k, and the bound tends to rho."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(2, 60))
        a = rng.normal(size=(n, n)) * rng.uniform(0.01, 10.0)
        rho = float(np.max(np.abs(np.linalg.eigvals(a))))
        for squarings in (0, 2, 5):
            assert radius_bound(a, squarings) >= rho * (1 - 1e-12)
        assert radius_bound(a, 14, stop_below=0.0) == pytest.approx(rho, rel=2e-3)
    assert radius_bound(np.zeros((4, 4))) == 0.0
    assert radius_bound(np.diag([1e200, 1e-3])) == pytest.approx(1e200, rel=1e-9)  # no overflow


def test_chatter_check_agrees_with_the_eigenvalues_on_the_example(pocket):
    """Along the first pass at the paper's forces: the bound proves every position stable
    and never lies below the eigenvalue; the eigenvalue route matches the chatter module."""
    ev = PassEvaluator(pocket, 1, "liftoff-restraint")
    f = np.array([6830.0, 4330.0])
    dyn = dynamics_at(pocket, ev.setup, f)
    pc = PassChatter(pocket, ev.setup)
    exact, bound = pc.check(dyn, exact=True), pc.check(dyn)
    assert exact.stable and bound.stable and np.all(exact.exact) and not np.any(bound.exact)
    assert np.all(bound.spectral_radius >= exact.spectral_radius - 1e-12)
    p = 7
    system = cutting_point_system(pocket, ev.setup, dyn, p)
    rho = monodromy_spectral_radius(system, pocket.cutting.spindle_speed_rpm, ev.setup.axial_depth_m,
                                    milling_cut(pocket), pc.intervals)
    assert exact.spectral_radius[list(exact.positions).index(p)] == pytest.approx(rho, rel=1e-12)


# --------------------------------------------------------------------------- the criteria


def _checks(pocket, chatter_stable, decides=True):
    n = pocket.fixture.n_contacts
    z = np.zeros(n)
    return Checks(names=pocket.fixture.names, liftoff_m=z - 1e-6, liftoff_ratio=z + 0.5,
                  liftoff_ratio_along_pass=np.zeros((3, n)) + 0.5, slip_ratio=z + 0.5,
                  slip_ratio_along_pass=np.zeros((3, n)) + 0.5, restraint_load_factor=2.0,
                  static_lifted=np.zeros(n, bool), chatter_spectral_radius=1.2 if chatter_stable is False else 0.5,
                  chatter_stable=chatter_stable, chatter_decides=decides)


@pytest.mark.parametrize("name", ["liftoff-restraint", "paper"])
def test_every_fast_criterion_needs_chatter_evaluated_and_absent(pocket, name):
    rule = get_criterion(name)
    assert rule.verdict(_checks(pocket, True)).stable
    chat = rule.verdict(_checks(pocket, False))
    assert not chat.stable and chat.limiting_check == "chatter" and chat.violation == pytest.approx(0.2)
    assert not rule.verdict(_checks(pocket, None)).stable  # not evaluated: nothing is stable
    assert rule.verdict(_checks(pocket, False, decides=False)).stable  # analysis.chatter: report


def test_the_certified_criterion_is_decided_by_chatter_too(pocket):
    """The bug of issue 22: the nonlinear criterion's verdict ignored the chatter verdict."""
    ev = PassEvaluator(pocket, 1, "liftoff-restraint")
    f = np.array([9000.0, 16000.0])
    fast = ev(f, all_checks=True)
    from clampopt.checks.nonlinear import simulate_pass_nonlinear
    from dataclasses import replace

    check = simulate_pass_nonlinear(pocket, ev.setup, f, positions=[0, 10], revolutions=8)
    rule = get_criterion("nonlinear")
    assert check.stable and rule.verdict(fast, check).stable
    chat = rule.verdict(replace(fast, chatter_stable=False, chatter_spectral_radius=1.93), check)
    assert not chat.stable and chat.limiting_check == "chatter"
    unknown = rule.verdict(replace(fast, chatter_stable=None), check)
    assert not unknown.stable and unknown.limiting_check == "chatter not evaluated"


# --------------------------------------------------------------------------- the regenerative arbiter


def test_regenerative_kernel_matches_its_numpy_twin(pocket):
    """The compiled integrator with the regenerative cut against the plain-Python reference
    (tool modes, delayed chip, teeth thrown out of the cut, contact laws), 600 steps."""
    ev = PassEvaluator(pocket, 1, "liftoff-restraint")
    from clampopt.checks import nonlinear as nl

    s, p, f = ev.setup, 3, np.array([6830.0, 4330.0])
    static = nl.solve_static(s.problems[p], f)
    m, k, c, k_c = nl.linear_matrices(s, p, static, pocket.damping)
    spr, dt = 512, 2 * np.pi / s.spindle_omega_rad_per_s / 512
    wr = np.ascontiguousarray(s.wrench[p])
    a_vel, b_vel, v_map = nl._velocity_update(m, k, c, k_c, wr, dt, "elastic")
    cp = nl._contact_params(pocket, s.problems[p].laws, static, k_c, f, 0, "locked")
    st0 = nl._initial_tangential_state(static, cp.k_pre, "elastic")
    p0, const, _ = nl._static_balance(cp, st0, wr, s.problems[p].gravity_wrench)
    rg = regen_system(pocket, s, p, spr, dt, load_scale=3.0)  # deep: teeth leave the cut
    system = NonlinearSystem(a_vel, b_vel, wr, v_map, np.zeros((1, 6)), const)
    stepping = NonlinearStepping(600, spr, 100, 1, dt)
    out = integrate_contact_nonlinear(system, stepping, cp, st0, p0, rg)
    ref_q, ref_x, ref_r, ref_f = integrate_contact_nonlinear_reference(system, stepping, cp, st0, rg)
    scale_q = np.abs(ref_q).max()
    assert np.abs(out[0] - ref_q).max() < 1e-9 * scale_q
    assert np.abs(out[10] - ref_r).max() < 1e-9 * np.abs(ref_r).max()
    assert np.abs(out[11] - ref_f).max() < 1e-8 * np.abs(ref_f).max()


def test_regenerative_arbiter_reduces_to_the_kinematic_one_below_the_limit(pocket):
    """Below the stability limit (rho = 0.80 here) the regenerative chip dies out: same
    verdict, contact forces within 1 % of the kinematic arbiter's after the transient, and
    the defect decays at the monodromy spectral radius's rate."""
    ev = PassEvaluator(pocket, 1, "liftoff-restraint")
    f = np.array([12000.0, 20000.0])
    for p in (0, 10):
        kin = simulate_nonlinear(pocket, ev.setup, p, f, regenerative=False)
        reg = simulate_nonlinear(pocket, ev.setup, p, f)
        assert kin.stable and reg.stable and reg.regeneration is not None and not reg.chatters
        last = slice(-len(kin.time_s) // kin.revolutions, None)  # the last revolution
        t_k, t_r = kin.time_s[last] - kin.time_s[last][0], reg.time_s[last] - reg.time_s[last][0]
        p_kin = np.stack([np.interp(t_r, t_k, kin.normal_force_n[last][:, i]) for i in range(kin.normal_force_n.shape[1])],
                         axis=1)
        err = np.abs(reg.normal_force_n[last] - p_kin).max(axis=0) / np.abs(kin.normal_force_n[last]).max(axis=0)
        assert err.max() < 0.01
        rho = PassChatter(pocket, ev.setup).check(dynamics_at(pocket, ev.setup, f), positions=[p], exact=True)
        assert reg.regeneration.growth_per_tooth == pytest.approx(float(rho.spectral_radius[0]), rel=0.03)


def _speed_case(pocket, rpm):
    return modified(pocket, {"cutting": {"spindle_speed_rpm": rpm, "feed_rate_mm_per_s": 100.0 * rpm / 2500.0}})


@pytest.mark.parametrize("rpm", [3000, 11500, 15000])  # low speed; between two lobes; on the flank of the big lobe
def test_regenerative_arbiter_onset_matches_the_full_discretisation(pocket, rpm):
    """The onset of growth in the regenerative arbiter lies within 2 % of the critical depth of
    the full discretisation (160 intervals) of the same, linearised system: the growth factor
    a tooth period, interpolated in depth, crosses 1 within 0.98..1.02 a_crit."""
    case = _speed_case(pocket, rpm)
    ev = PassEvaluator(case, 1, "liftoff-restraint")
    p = 10
    system = cutting_point_system(case, ev.setup, dynamics_at(case, ev.setup, HELD), p)
    a_c = critical_depth(system, rpm, milling_cut(case), 160, rtol=1e-5)
    ratios = np.array([0.97, 1.0, 1.03])
    g = np.array([simulate_nonlinear(case, ev.setup, p, HELD, revolutions=40,
                                     load_scale=r * a_c / ev.setup.axial_depth_m).regeneration.growth_per_tooth
                  for r in ratios])
    assert g[0] < 1.0 < g[-1]
    onset = float(np.interp(1.0, g, ratios))  # g increases with the depth
    assert abs(onset - 1.0) < 0.02, (onset, g)


def test_growth_fit_recovers_an_exponential():
    e = 1e-6 * 0.9 ** (4 * np.arange(30))
    assert growth_per_tooth(e, 5, 4, 1e-30) == pytest.approx(0.9, rel=1e-9)
    assert np.isnan(growth_per_tooth(np.full(30, 1e-40), 5, 4, 1e-30))  # decayed to round-off


# --------------------------------------------------------------------------- optimize and stability


def _deep(pocket_dict, depth_mm):
    def edit(d):
        d["cutting"]["axial_depth_mm"] = depth_mm
        d["tool_path"]["depth_per_level_mm"] = depth_mm
    return variant(pocket_dict, edit)


@pytest.mark.slow
def test_a_cut_that_chatters_for_every_clamp_force_gets_depth_and_speed_advice(tmp_path, pocket_dict, capsys):
    """20 mm deep at 2500 rpm chatters at every force within the bounds (the tool mode
    decides): exit 4, the largest chatter-free depth (checked here against the spectral
    radius just below and above it) and the nearest chatter-free speed; at half the depth the
    answer is certified and chatter-free."""
    path = write_config(tmp_path, _deep(pocket_dict, 20))
    out = tmp_path / "o.h5"
    code = main(["optimize", str(path), "--pass", "first", "--no-plots", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 4
    assert "chatters for every clamp force" in err and "largest chatter-free axial depth" in err
    with h5py.File(out) as f:
        lim = f["optimize/chatter_limit"]
        a_lim, below, above = (float(lim[k][()]) for k in ("max_axial_depth_m", "speed_below_rpm", "speed_above_rpm"))
        forces = lim["clamp_forces_n"][()]
        assert f["stability/limiting_check"][()].decode() == "chatter"
        assert f["stability/chatter_spectral_radius"][()] > 1
    assert 0.005 < a_lim < 0.02 and (np.isfinite(below) or np.isfinite(above))
    from clampopt.io.config import load_config

    case = load_config(path)
    ev = PassEvaluator(case, 1, "liftoff-restraint")
    dyn = dynamics_at(case, ev.setup, forces)
    pc = PassChatter(case, ev.setup)
    for p in pc.positions:  # chatter-free just below a_lim at every position, chatters just above at one
        system, cut, _ = pc.system_at(dyn, p)
        assert monodromy_spectral_radius(system, case.cutting.spindle_speed_rpm, 0.995 * a_lim, cut, 40) < 1
    rho_above = [monodromy_spectral_radius(*pc.system_at(dyn, p)[:1], case.cutting.spindle_speed_rpm,
                                           1.005 * a_lim, pc.system_at(dyn, p)[1], 40) for p in pc.positions]
    assert max(rho_above) >= 1
    half = write_config(tmp_path, _deep(pocket_dict, 10), "half.yaml")
    out2 = tmp_path / "half.h5"
    assert main(["optimize", str(half), "--pass", "first", "--no-plots", "-o", str(out2)]) == 0
    with h5py.File(out2) as f:
        assert bool(f["optimize/stable"][()]) and f["stability/chatter_spectral_radius"][()] < 1
        assert f["optimize/chatter_limit/depth_ratio"][()] < 1


def _fixture_chatter_case(pocket):
    """A stiff spindle (5e9 N/m) at 3500 rpm (tooth frequency 233 Hz, the fixture's lowest
    mode near 206 Hz), 20 mm deep: the fixture modes on their Hertz contacts decide chatter,
    and stiffer (more preloaded) contacts cure it (rho 1.26 at 1000 N a clamp, 0.92 at 8000 N).
    A fine finishing cut (0.02 mm a tooth, no edge forces) keeps the contact checks from
    needing more force than chatter does."""
    return modified(pocket, {"spindle": {"x": {"stiffness_n_per_m": 5e9}, "y": {"stiffness_n_per_m": 5e9}},
                             "cutting": {"axial_depth_mm": 20, "spindle_speed_rpm": 3500, "feed_rate_mm_per_s": 4.66},
                             "tool_path": {"depth_per_level_mm": 20},
                             "cutting_coefficients": {"tangential_edge_n_per_mm": 0, "radial_edge_n_per_mm": 0,
                                                      "axial_edge_n_per_mm": 0}})


@pytest.mark.slow
@pytest.mark.parametrize("criterion", ["liftoff-restraint", "nonlinear"])
def test_clamp_forces_decide_chatter(pocket, criterion):
    """Where the fixture mode decides chatter, the answer with chatter deciding is chatter-free
    and larger than the answer that ignores it (analysis.chatter: report), which chatters."""
    case = _fixture_chatter_case(pocket)
    ignoring = modified(case, {"analysis": {"chatter": "report"}})
    decided = run_optimize(case, 1, optimize_options(case, criterion=criterion)).result
    ignored = run_optimize(ignoring, 1, optimize_options(ignoring, criterion=criterion)).result
    assert decided.stable and decided.margins.chatter_stable
    assert ignored.stable and ignored.margins.chatter_stable is False  # reported, not deciding
    assert decided.norm_n > 1.05 * ignored.norm_n
    assert decided.margins.chatter_spectral_radius > 0.99  # chatter is what decides


def test_chatter_report_option_is_said_first(tmp_path, pocket_dict, capsys):
    """analysis.chatter: report: a cut that chatters is not unstable for it, and the result
    file and the terminal say first that chatter did not decide."""
    d = _deep(pocket_dict, 20)
    d["analysis"]["chatter"] = "report"
    path = write_config(tmp_path, d)
    out = tmp_path / "s.h5"
    main(["stability", str(path), "--pass", "first", "--criterion", "liftoff-restraint", "--clamp-forces",
          "30000,30000", "--no-plots", "-o", str(out)])
    cap = capsys.readouterr()
    assert cap.err.splitlines()[0].startswith("warning: analysis.chatter: report")
    with h5py.File(out) as f:
        assert "did not decide" in f.attrs["warning"]
        assert not bool(f["stability/chatter_decides"][()]) and f["stability/chatter_spectral_radius"][()] > 1
        assert f["stability/limiting_check"][()].decode() != "chatter"
