"""Stability checks (docs/model.md Section 7): the closed-form restraint check against plain
linear programmes, hand cases, consistency of the verdict, and the CLI exit statuses."""

import numpy as np
import pytest
from scipy.optimize import linprog

from clampopt.cli import main
from clampopt.io.config import modified
from clampopt.checks.restraint import contact_generators, load_factor, restraint_set
from clampopt.checks.stability import PassEvaluator

from .conftest import POCKET, case_from, variant

L = 0.15


def plain_lp_factor(fixture, n_sides, clamp_forces, w_g, w_m, p_min=0.0):
    """max lambda s.t. sum alpha_ik g_ik + sum_j F_j sum_k beta_jk v_jk + sum_i p_min n_i
    = -(w_g + lambda w_m), alpha, beta >= 0, sum_k beta_jk = 1 (scaled wrench space)."""
    gen = contact_generators(fixture, n_sides, L)
    nl = fixture.n_locators
    cols = [gen[i].T for i in range(nl)]  # cone edges
    clamp_cols = [clamp_forces[j] * gen[nl + j].T for j in range(fixture.n_clamps)]
    a_loc = np.hstack(cols)
    a_cl = np.hstack(clamp_cols)
    scale = np.array([1, 1, 1, 1 / L, 1 / L, 1 / L])
    wg, wm = w_g * scale, w_m * scale
    from clampopt.model.fixture import wrench_matrix
    w0 = wrench_matrix(fixture.positions_m, fixture.frames, np.zeros(3))
    w0[3:] /= L
    shift = p_min * sum(w0[:, 3 * i + 2] for i in range(nl))
    n_a, n_b = a_loc.shape[1], a_cl.shape[1]
    a_eq = np.hstack([a_loc, a_cl, wm[:, None]])
    b_eq = -wg - shift
    simplex = np.zeros((fixture.n_clamps, n_a + n_b + 1))
    for j in range(fixture.n_clamps):
        simplex[j, n_a + j * n_sides: n_a + (j + 1) * n_sides] = 1.0
    a_eq = np.vstack([a_eq, simplex])
    b_eq = np.concatenate([b_eq, np.ones(fixture.n_clamps)])
    cost = np.zeros(n_a + n_b + 1)
    cost[-1] = -1.0
    bounds = [(0, None)] * (n_a + n_b) + [(None, 1e6)]
    res = linprog(cost, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    if res.status == 2:
        return -np.inf
    return np.inf if res.x[-1] >= 1e6 * (1 - 1e-9) else res.x[-1]  # unbounded in this direction


def feasible(fixture, n_sides, clamp_forces, load):
    gen = contact_generators(fixture, n_sides, L)
    nl = fixture.n_locators
    a_loc = np.hstack([gen[i].T for i in range(nl)])
    a_cl = np.hstack([clamp_forces[j] * gen[nl + j].T for j in range(fixture.n_clamps)])
    n_a, n_b = a_loc.shape[1], a_cl.shape[1]
    scale = np.array([1, 1, 1, 1 / L, 1 / L, 1 / L])
    simplex = np.zeros((fixture.n_clamps, n_a + n_b))
    for j in range(fixture.n_clamps):
        simplex[j, n_a + j * n_sides: n_a + (j + 1) * n_sides] = 1.0
    res = linprog(np.zeros(n_a + n_b), A_eq=np.vstack([np.hstack([a_loc, a_cl]), simplex]),
                  b_eq=np.concatenate([-load * scale, np.ones(fixture.n_clamps)]), bounds=[(0, None)] * (n_a + n_b),
                  method="highs")
    return res.status == 0


@pytest.fixture(scope="module")
def rset(pocket):
    return restraint_set(pocket.fixture, 8, L)


def random_loads(rng, n):
    w_g = np.array([0, 0, -715.0, 0, 0, 0])
    w_m = np.column_stack([rng.normal(0, 2000, (n, 3)), rng.normal(0, 300, (n, 3))])
    return w_g, w_m


def test_closed_form_restraint_matches_plain_lp(pocket, rset):
    rng = np.random.default_rng(1)
    w_g, w_m = random_loads(rng, 40)
    for forces in ([6830.0, 4330.0], [1500.0, 3000.0]):
        lam = load_factor(rset, forces, w_g[None], w_m[None])  # one group of 40 instants
        per_instant = [load_factor(rset, forces, w_g[None], w[None, None])[0] for w in w_m]
        ref = [plain_lp_factor(pocket.fixture, 8, forces, w_g, w) for w in w_m]
        assert per_instant == pytest.approx(ref, rel=1e-6, abs=1e-9)
        assert lam[0] == pytest.approx(min(ref), rel=1e-6)


def test_load_factor_against_bisection(pocket, rset):
    rng = np.random.default_rng(2)
    w_g, w_m = random_loads(rng, 5)
    forces = [5000.0, 3000.0]
    for w in w_m:
        lam = load_factor(rset, forces, w_g[None], w[None, None])[0]
        lo, hi = 0.0, 100.0
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if feasible(pocket.fixture, 8, forces, w_g + mid * w) else (lo, mid)
        assert lam == pytest.approx(lo, rel=1e-6, abs=1e-9)


def test_minimum_locator_force(pocket, rset):
    """P_min shifts every locator's normal force; the closed form matches the plain LP."""
    rng = np.random.default_rng(3)
    w_g, w_m = random_loads(rng, 6)
    forces = [6000.0, 4000.0]
    for w in w_m:
        lam = load_factor(rset, forces, w_g[None], w[None, None], min_locator_force_n=100.0)[0]
        ref = plain_lp_factor(pocket.fixture, 8, forces, w_g, w, p_min=100.0)
        assert lam == pytest.approx(ref, rel=1e-6, abs=1e-9)


def test_frictionless_restraint_is_positive_unique_equilibrium(pocket_dict):
    """With mu = 0 the locator forces are the unique solution of the six equilibrium
    equations; lambda is where the first of them reaches zero."""
    case = case_from(variant(pocket_dict, lambda d: d["fixture"].update(friction_coefficient=0.0)))
    fx = case.fixture
    rs = restraint_set(fx, 8, L)
    from clampopt.model.fixture import wrench_matrix
    w0 = wrench_matrix(fx.positions_m, fx.frames, np.zeros(3))
    normals = w0[:, 2::3]
    forces = np.array([6000.0, 4000.0])
    w_g = np.array([0, 0, -715.0, 0, 0, 0])
    w_m = np.array([-800.0, 300.0, 100.0, 20.0, -35.0, 10.0])
    base = np.linalg.solve(normals[:, :6], -w_g - normals[:, 6:] @ forces)
    rate = np.linalg.solve(normals[:, :6], -w_m)
    lam_hand = min(b / -r for b, r in zip(base, rate) if r < 0)
    lam = load_factor(rs, forces, w_g[None], w_m[None, None])[0]
    assert lam == pytest.approx(lam_hand, rel=1e-9)


@pytest.fixture(scope="module")
def evaluator(pocket):
    return PassEvaluator(pocket, 1)


def test_verdict_is_the_configured_checks(evaluator, pocket):
    for forces in ([1000, 1000], [6830, 4330], [20000, 15000], [40000, 30000]):
        m = evaluator(forces)
        default_ok = np.all(m.liftoff_m <= 0) and m.restraint_load_factor >= 1
        assert m.stable == default_ok
    paper = PassEvaluator(pocket, 1, "paper", setup=evaluator.setup)
    for forces in ([6830, 4330], [40000, 30000]):
        m = paper(forces)
        assert m.stable == bool(np.all(m.liftoff_m <= 0) and np.all(m.slip_n <= 0))


def test_margins_move_the_right_way(evaluator, pocket):
    low, high = evaluator([3000, 2000]), evaluator([9000, 6000])
    assert high.restraint_load_factor > low.restraint_load_factor
    assert np.all(high.liftoff_ratio[:6] < low.liftoff_ratio[:6])
    slippery = modified(pocket, {"fixture": {"friction_coefficient": 0.2}})
    m = PassEvaluator(slippery, 1, setup=None)([9000, 6000])
    assert m.restraint_load_factor < high.restraint_load_factor


def test_quasi_static_equals_dynamic_far_below_resonance(pocket):
    slow = modified(pocket, {"cutting": {"spindle_speed_rpm": 10.0, "feed_rate_mm_per_s": 0.4}})
    dyn = PassEvaluator(slow, 1)([6830, 4330])
    qs = PassEvaluator(slow, 1, quasi_static=True)([6830, 4330])
    assert dyn.liftoff_ratio == pytest.approx(qs.liftoff_ratio, abs=0.01 * np.abs(qs.liftoff_ratio).max())
    assert dyn.restraint_load_factor == pytest.approx(qs.restraint_load_factor, rel=0.01)
    near = PassEvaluator(pocket, 1)([6830, 4330])
    near_qs = PassEvaluator(pocket, 1, quasi_static=True)([6830, 4330])
    assert near.liftoff_ratio.max() > 1.3 * near_qs.liftoff_ratio.max()


def test_example_at_1000_n_is_unstable_and_names_contact(evaluator):
    """The limiting check is the one with the largest utilisation: at 1 kN per clamp the
    lift-off ratio of L2 (about 10.5: its dynamic separation is ten times its static
    approach) exceeds the restraint utilisation 1/lambda (about 4.9), so L2 lift-off
    limits; L2 is also the contact the paper's forces separate (docs/model.md Section 11)."""
    m = evaluator([1000, 1000])
    assert not m.stable
    i = int(np.argmax(m.liftoff_ratio))
    assert m.names[i] == "L2"
    assert m.liftoff_ratio[i] > 1.0 / m.restraint_load_factor > 1.0  # both checks fail, lift-off by more
    assert (m.limiting_check, m.limiting_contact) == ("lift-off", "L2")
    assert m.utilization == pytest.approx(m.liftoff_ratio[i], rel=1e-12)


def test_cli_exit_statuses(tmp_path, capsys):
    out = tmp_path / "s.h5"
    fast = ["--criterion", "liftoff-restraint"]
    assert main(["stability", str(POCKET), "--clamp-forces", "40000,30000", "-o", str(out), "--no-plots"] + fast) == 0
    assert main(["stability", str(POCKET), "--clamp-forces", "1000,1000", "-o", str(out), "--no-plots"] + fast) == 3
    assert main(["stability", str(POCKET), "--criterion", "strict", "--no-plots"]) == 2
    text = capsys.readouterr().out
    assert "verdict" in text and "UNSTABLE" in text
    import h5py
    with h5py.File(out) as f:
        for name in ("liftoff_m", "slip_n", "liftoff_ratio", "slip_ratio"):
            assert f[f"stability/{name}"].shape == (8,)
        assert f["stability/worst_tool_position_m"].shape == (8, 3)
        assert f["stability/restraint_worst_tool_position_m"].shape == (3,)
        assert not f["stability/stable"][()]
        # the same verdict as test_example_at_1000_n_is_unstable_and_names_contact
        assert f["stability/limiting_contact"][()].decode() == "L2"
        assert f["stability/limiting_check"][()].decode() == "lift-off"


def test_quasi_static_block_every_check_against_equilibrium(pocket):
    """A slowly cut block (10 rpm: no inertia) under a known force history: lift-off, slip
    and restraint against the equilibrium solution computed independently at each instant
    (direct solve K d = G(t), nonlinear Hertz law, per-instant linear programme)."""
    slow = modified(pocket, {"cutting": {"spindle_speed_rpm": 10.0, "radial_depth_mm": 25.4,
                                         "feed_rate_mm_per_s": 0.4},
                             "cutting_coefficients": {"tangential_edge_n_per_mm": 0.0, "radial_edge_n_per_mm": 0.0},
                             "analysis": {"sample_spacing_mm": 200.0, "steps_per_tooth": 128, "harmonics": 64}})
    ev = PassEvaluator(slow, 1, quasi_static=True)
    forces = np.array([6830.0, 4330.0])
    m = ev(forces)
    s = ev.setup
    from clampopt.model.response import pass_dynamics, static_along_pass
    st = static_along_pass(s, forces)
    dyn = pass_dynamics(slow, s, forces, st)
    laws = slow.fixture.laws
    lift, slip, lam = [], [], []
    for p in range(s.n_positions):
        g = s.generalized_force[p][ev.instants]  # (n_i, 6) about the CoM
        q = np.linalg.solve(dyn.stiffness_matrix[p], g.T).T
        d = (q @ s.wrench[p]).reshape(len(g), -1, 3)
        delta = st.normal_approach_m[p]
        lift.append((d[..., 2] / delta).max(axis=0))
        p_t = laws.normal_force_n(delta - d[..., 2])
        q_t = st.tangential_force_n[p] - st.stiffness_n_per_m[p, :, :2] * d[..., :2]
        with np.errstate(divide="ignore"):  # a lifted contact has P = 0: ratio inf on both sides
            slip.append((np.linalg.norm(q_t, axis=-1) / (laws.friction_coefficient * p_t)).max(axis=0))
        com = s.masses[p].center_of_mass_m
        w_g = np.concatenate([s.problems[p].gravity_wrench[:3], np.cross(com, s.problems[p].gravity_wrench[:3])])
        for w in g[::8]:
            w_o = np.concatenate([w[:3], w[3:] + np.cross(com, w[:3])])
            lam.append(plain_lp_factor(slow.fixture, 8, forces, w_g, w_o))
    peak = np.max(np.abs(np.max(lift, axis=0)))
    assert m.liftoff_ratio == pytest.approx(np.max(lift, axis=0), abs=0.01 * peak)
    assert m.slip_ratio == pytest.approx(np.max(slip, axis=0), rel=0.02)
    assert m.restraint_load_factor <= min(lam) * (1 + 1e-6)  # every instant, not only the sampled ones
    assert m.restraint_load_factor == pytest.approx(min(lam), rel=0.02)
