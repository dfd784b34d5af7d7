"""Every compiled kernel of :mod:`clampopt.kernels` against its plain numpy reference
(seeded random inputs and edge cases); the restraint kernels in test_kernels_restraint.py."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import minimize

from clampopt.kernels.chatter import (FDMap, SDMap, expm, expm_reference, fd_monodromy, fd_monodromy_reference,
                                     monodromy, monodromy_reference)
from clampopt.kernels.contact import series_force, series_normal_force, series_normal_force_reference
from clampopt.kernels.cutting import ToolParams, tool_force, tool_force_reference
from clampopt.kernels.nonlinear import (ContactOutput, ContactParams, NonlinearStepping, NonlinearSystem,
                                        TangentialState, contact_forces, integrate_contact_nonlinear)
from clampopt.kernels.nonlinear_reference import contact_forces_reference, integrate_contact_nonlinear_reference
from clampopt.kernels.statics import (BarrierSchedule, EnergyParams, barrier_solve, block_workspace,
                                      call_barrier_solve, centring_derivatives, centring_derivatives_reference,
                                      centring_value, centring_value_reference, energy_reference,
                                      newton_direction_blocks)
from clampopt.kernels.timedomain import (PassMatrices, Stepping, integrate_linear_pass,
                                         integrate_linear_pass_reference)
from clampopt.model.cutting import cutting_force_pass_frame, tool_params


def rel_err(a, b) -> float:
    """max |a - b| / max(|b|, tiny)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


# --------------------------------------------------------------------------- contact


def test_series_normal_force_matches_reference_and_inverts_the_law():
    rng = np.random.default_rng(1)
    n_c = 6
    kappa = rng.uniform(1e-8, 5e-7, n_c)
    lin = rng.uniform(0.0, 5e-9, n_c)
    lin[0] = 0.0  # pure Hertz
    p = rng.uniform(0.0, 2e4, (40, n_c))
    approach = kappa * np.cbrt(p * p) + lin * p
    approach[0], approach[1], approach[2] = 0.0, -1e-6, 1e-300  # zero, negative (separation), tiny
    got = series_normal_force(np.ascontiguousarray(approach), kappa, lin)
    ref = series_normal_force_reference(approach, kappa, lin)
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=0.0)
    assert np.all(got[:2] == 0.0)
    np.testing.assert_allclose(got[3:], p[3:], rtol=1e-10)
    # the scalar kernel is the same formula
    assert all(series_force(approach[5, i], kappa[i], lin[i]) == got[5, i] for i in range(n_c))


def test_series_normal_force_extreme_compliance_ratios():
    kappa = np.array([1e-7, 1e-7, 1e-12])
    lin = np.array([1e-15, 1e-5, 1e-9])
    approach = np.array([[1e-9, 1e-9, 1e-9], [1e-3, 1e-3, 1e-3]])
    got = series_normal_force(approach, kappa, lin)
    np.testing.assert_allclose(got, series_normal_force_reference(approach, kappa, lin), rtol=1e-13)
    back = kappa * np.cbrt(got * got) + lin * got
    np.testing.assert_allclose(back, approach, rtol=1e-12)


# --------------------------------------------------------------------------- cutting


def random_tool(rng, helix=True, n_teeth=3, n_slices=4) -> ToolParams:
    return ToolParams(
        feed_per_tooth_m=1e-4, n_teeth=n_teeth, dz_m=np.full(n_slices, 1e-3),
        lag_rad=np.linspace(0.0, 0.3, n_slices) if helix else np.zeros(n_slices),
        arcs_rad=np.array([[float(rng.uniform(0.0, 0.5)), float(rng.uniform(0.6, 1.0))],
                           [float(rng.uniform(2.0, 2.5)), float(rng.uniform(2.6, np.pi))]]),
        runout_step_m=rng.normal(0.0, 5e-6, n_teeth), k_tc=7e8, k_rc=2.5e8, k_ac=1e8, k_te=2e4, k_re=1.5e4,
        k_ae=5e3, helix=helix)


@pytest.mark.parametrize("helix", [True, False])
def test_tool_force_matches_reference(helix):
    rng = np.random.default_rng(2)
    tool = random_tool(rng, helix)
    phi = np.concatenate([rng.uniform(-10.0, 40.0, 200), [0.0, *tool.arcs_rad.ravel(), 2 * np.pi]])
    regen = rng.normal(0.0, 2e-4, (phi.size, 2))  # large enough that some chips vanish
    ref = tool_force_reference(tool, phi, regen)
    out = np.zeros(3)
    got = np.zeros_like(ref)
    for k in range(phi.size):
        tool_force(phi[k], tool, 1.0, regen[k, 0], regen[k, 1], out)
        got[k] = out
    scale = np.abs(ref).max()
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-12 * scale)
    assert helix or np.all(got[:, 2] == 0.0)
    tool_force(phi[0], tool, 0.25, regen[0, 0], regen[0, 1], out)
    np.testing.assert_allclose(out, 0.25 * ref[0], rtol=0.0, atol=1e-12 * scale)


def test_tool_force_matches_cutting_force_pass_frame(pocket):
    cut = pocket.cutting
    t = np.linspace(0.0, 3 * cut.tooth_period_s * cut.flutes, 301)
    rng = np.random.default_rng(3)
    regen = rng.normal(0.0, 3e-5, (t.size, 2))
    ref = cutting_force_pass_frame(cut, t, None, regen)
    tool = tool_params(cut)
    omega = 2 * np.pi * cut.spindle_speed_rpm / 60.0
    out = np.zeros(3)
    got = np.zeros_like(ref)
    for k in range(t.size):
        tool_force(omega * t[k], tool, 1.0, regen[k, 0], regen[k, 1], out)
        got[k] = out
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-12 * np.abs(ref).max())


# --------------------------------------------------------------------------- time domain


def test_integrate_linear_pass_matches_reference():
    rng = np.random.default_rng(4)
    n_x, n_pos, n_steps = 8, 3, 90
    dt = 1e-4
    phis, g0, g1 = [], [], []
    for _ in range(n_pos):
        a = rng.normal(0.0, 300.0, (n_x, n_x)) - 2000.0 * np.eye(n_x)
        phis.append(scipy.linalg.expm(a * dt))
        g0.append(rng.normal(0.0, 1e-7, (n_x, 3)))
        g1.append(rng.normal(0.0, 1e-7, (n_x, 3)))
    mats = PassMatrices(np.array(phis), np.array(g0), np.array(g1), rng.normal(0.0, 1.0, (n_pos, 2, n_x)),
                        np.minimum(np.arange(n_steps + 1) // 30, n_pos - 1).astype(np.int64))
    tool = random_tool(rng, helix=True)
    for regen, ramp in ((True, 25), (False, 0), (True, 0)):
        stepping = Stepping(n_steps, 12, dt, 2 * np.pi * 100.0, ramp, regen)
        x0 = rng.normal(0.0, 1e-6, n_x)
        xs, f = integrate_linear_pass(x0, mats, stepping, tool)
        xs_ref, f_ref = integrate_linear_pass_reference(x0, mats, stepping, tool)
        assert rel_err(xs, xs_ref) < 1e-10
        assert rel_err(f, f_ref) < 1e-10


# --------------------------------------------------------------------------- statics


def energy_params(rng, n_c, capped=True, flexible=False) -> EnergyParams:
    """Random constants; ``flexible``: with a workpiece compliance coupling every contact (a
    random positive semi-definite C of rank 3 n_c - 6, like a free body's, and a weight term)."""
    mu = rng.uniform(0.2, 0.5, n_c)
    mu[0] = 0.0  # a frictionless contact: -log P barrier
    cap = np.full(n_c, np.inf)
    if capped:
        cap[1] = 5e3
    nv = 3 * n_c
    if flexible:
        b = rng.normal(0.0, 1.0, (nv, max(nv - 6, 1)))
        flex, flex_lin = 1e-10 * b @ b.T / nv, rng.normal(0.0, 1e-7, nv)
    else:
        flex, flex_lin = np.zeros((0, 0)), np.zeros(0)
    return EnergyParams(rng.uniform(1e-8, 1e-7, n_c), rng.uniform(1e-10, 1e-9, n_c), rng.uniform(1e-7, 1e-6, n_c),
                        rng.uniform(1e-10, 1e-9, n_c), rng.uniform(1e-10, 1e-9, n_c), mu**2, mu > 0, cap,
                        flex, flex_lin)


def interior_point(rng, e: EnergyParams) -> np.ndarray:
    n_c = e.kappa.shape[0]
    p = rng.uniform(500.0, 3000.0, n_c)
    ang = rng.uniform(0, 2 * np.pi, n_c)
    r = rng.uniform(0.1, 0.8, n_c) * np.sqrt(e.mu2) * p
    return np.column_stack([r * np.cos(ang), r * np.sin(ang), p])


@pytest.mark.parametrize("flexible", [False, True])
def test_centring_value_and_derivatives_match_reference(flexible):
    rng = np.random.default_rng(5)
    e = energy_params(rng, 5, flexible=flexible)
    grad = np.zeros(15)
    kkt = np.zeros((15 + 4, 15 + 4))
    for t in (1e-3, 1.0, 1e6):
        x = interior_point(rng, e)
        v = centring_value(x, t, e)
        assert abs(v - centring_value_reference(x, t, e)) <= 1e-12 * max(abs(v), 1.0)
        centring_derivatives(x, t, e, grad, kkt)
        g_ref, h_ref = centring_derivatives_reference(x, t, e)
        assert rel_err(grad, g_ref) < 1e-12
        assert rel_err(kkt[:15, :15], h_ref) < 1e-12
        # the gradient is the derivative of the value (central differences)
        step = 1e-6 * np.maximum(np.abs(x.ravel()), 1.0)
        fd = np.array([(centring_value(x + (dk := np.eye(15)[k] * step[k]).reshape(5, 3), t, e)
                        - centring_value(x - dk.reshape(5, 3), t, e)) / (2 * step[k]) for k in range(15)])
        assert rel_err(fd, grad) < 1e-5
    # outside the domain: inf in both
    x = interior_point(rng, e)
    for bad in ((2, 2, -1.0), (3, 0, 1e9), (1, 2, 6e3)):
        y = x.copy()
        y[bad[0], bad[1]] = bad[2]
        assert centring_value(y, 1.0, e) == np.inf == centring_value_reference(y, 1.0, e)


def small_static_problem(rng, e: EnergyParams, n_rows: int):
    """A feasible start, ``n_rows`` random equilibrium rows plus the frictionless contacts'
    ``Q = 0`` rows (as in solve_static), their right-hand side, the barrier schedule and the
    start's energy."""
    n_c = e.kappa.shape[0]
    x_feas = interior_point(rng, e)
    x_feas[~e.cone, :2] = 0.0
    a = rng.normal(0.0, 1.0, (n_rows, 3 * n_c))
    for i in np.flatnonzero(~e.cone):
        rows = np.zeros((2, 3 * n_c))
        rows[0, 3 * i] = rows[1, 3 * i + 1] = 1.0
        a = np.vstack([a, rows])
    theta = float(2 * np.sum(e.cone) + np.sum(~e.cone))
    e0 = energy_reference(x_feas, e)
    return x_feas, a, a @ x_feas.ravel(), BarrierSchedule(theta / e0, theta / (1e-11 * e0), 1e-3, 50.0, 500), e0


@pytest.mark.parametrize("flexible", [False, True])
def test_barrier_solve_matches_scipy_on_a_small_problem(flexible):
    rng = np.random.default_rng(6)
    n_c = 3
    e = energy_params(rng, n_c, capped=False, flexible=flexible)
    x_feas, a, b, sched, e0 = small_static_problem(rng, e, 4)
    x, steps, t, _central, status = barrier_solve(x_feas, a, b, e, sched)
    assert np.array_equal(call_barrier_solve(x_feas, a, b, e, sched)[0], x)  # the python entry point
    assert status == 0 and steps > 0
    np.testing.assert_allclose(a @ x.ravel(), b, rtol=0.0, atol=1e-9 * np.abs(b).max())

    scale_n = 1e3  # scipy works in kN
    cone = [{"type": "ineq", "fun": (lambda u, i=i: e.mu2[i] * u[3 * i + 2] ** 2 - u[3 * i] ** 2 - u[3 * i + 1] ** 2)}
            for i in range(n_c) if e.cone[i]]
    equilibrium = {"type": "eq", "fun": lambda u: (a @ (scale_n * u) - b) / np.abs(b).max()}
    res = minimize(lambda u: energy_reference(scale_n * u, e) / e0, x_feas.ravel() / scale_n, method="SLSQP",
                   constraints=[equilibrium] + cone, bounds=[(None, None), (None, None), (1e-9, None)] * n_c,
                   options={"ftol": 1e-15, "maxiter": 1000})
    res.x *= scale_n
    assert res.success
    e_barrier, e_scipy = energy_reference(x, e), energy_reference(res.x, e)
    assert e_barrier <= e_scipy * (1 + 1e-9)  # the barrier's optimum is at least as good
    assert abs(e_barrier - e_scipy) <= 1e-7 * e_scipy
    np.testing.assert_allclose(x.ravel(), res.x, rtol=0.0, atol=1e-4 * np.abs(x).max())


@pytest.mark.parametrize("edge", [0.5, 1 - 1e-4])
def test_block_elimination_step_equals_the_dense_kkt_solve(edge):
    """The rigid workpiece's Newton step by block elimination (3x3 blocks, Schur complement)
    against ``numpy.linalg.solve`` on the whole KKT matrix, at barrier weights from 1e-3 to
    1e12, contacts at ``edge`` of their friction cone (KKT condition numbers 3e3 to 4e9):
    equal within the forward-error bound both methods share (10 cond(KKT) eps; observed
    1e-8 at the worst, 1e-12 below condition 1e8). On the examples' statics the two give the
    same Newton steps and solutions (docs/performance.md)."""
    rng = np.random.default_rng(17)
    n_c, m = 8, 8
    e = energy_params(rng, n_c, capped=True)
    x = interior_point(rng, e)
    x[2:, :2] *= edge * np.sqrt(e.mu2[2:])[:, None] * x[2:, 2:3] / np.linalg.norm(x[2:, :2], axis=1, keepdims=True)
    a = rng.normal(0.0, 1.0, (m, 3 * n_c))
    nv = 3 * n_c
    grad, kkt = np.zeros(nv), np.zeros((nv + m, nv + m))
    kkt[:nv, nv:], kkt[nv:, :nv] = a.T, a
    r = rng.normal(0.0, 1.0, m)
    for t in (1e-3, 1.0, 1e6, 1e12):
        centring_derivatives(x, t, e, grad, kkt)
        dense = np.linalg.solve(kkt, np.concatenate([-grad, -r]))
        sol = np.zeros(nv + m)
        assert newton_direction_blocks(kkt, a, grad, r, sol, block_workspace(nv, m))
        bound = 10 * np.linalg.cond(kkt) * np.finfo(float).eps
        assert bound < 1e-4  # the comparison means something
        np.testing.assert_allclose(sol[:nv], dense[:nv], rtol=0, atol=bound * np.abs(dense[:nv]).max())
        np.testing.assert_allclose(sol[nv:], dense[nv:], rtol=0, atol=bound * np.abs(dense[nv:]).max())


def test_block_step_converges_where_its_blocks_are_ill_conditioned():
    """A frictionless contact of tangential compliance 1e-16 m/N, its tangential forces pinned
    by equality rows: the KKT system is well-conditioned, its 3x3 block is not (elimination
    alone lost 8e-3 of the step and Newton stalled at its step limit). With the refinement
    step: the dense solve's Newton steps (within 2) and solution (the dense route forced here
    by a zero workpiece compliance, the flexible model's code path)."""
    for tangential in (1e-16, 1e-12):
        rng = np.random.default_rng(6)
        n_c = 6
        e = energy_params(rng, n_c, capped=False)
        e.c0[0], e.c1x[0], e.c1y[0] = 0.0, tangential, tangential  # contact 0 is frictionless
        x_feas, a, b, sched, _e0 = small_static_problem(rng, e, 6)
        x, steps, _t, _c, status = barrier_solve(x_feas, a, b, e, sched)
        dense = e._replace(flex=np.zeros((3 * n_c, 3 * n_c)), flex_lin=np.zeros(3 * n_c))
        x_d, steps_d, _t, _c, status_d = barrier_solve(x_feas, a, b, dense, sched)
        assert status == status_d == 0 and abs(steps - steps_d) <= 2
        np.testing.assert_allclose(x, x_d, rtol=0, atol=1e-9 * np.abs(x_d).max())


# --------------------------------------------------------------------------- nonlinear


def _contact_forces_against_reference(d, d_prev, cp, state):
    """One step of the compiled contact-force kernel against its numpy reference (same
    arithmetic: 1e-12); returns the kernel's output."""
    n_c = len(cp.delta)
    ref_state, ref_out = contact_forces_reference(d, d_prev, cp, state)
    got_state = TangentialState(*(s.copy() for s in state))
    out = ContactOutput(np.zeros(3 * n_c), np.zeros(3 * n_c), np.zeros(n_c), np.zeros(n_c))
    contact_forces(d, d_prev, cp, got_state, out)
    for got, ref in zip(out + got_state, ref_out + ref_state):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * max(np.abs(ref).max(), 1e-300))
    return out


def contact_setup(rng, n_c, mode):
    k_pre = rng.uniform(1e6, 1e7, (n_c, 2))
    k_pre[0] = 0.0
    force_clamp = np.zeros(n_c, np.bool_)
    force_clamp[-1] = True
    clamp_force = np.where(force_clamp, 2000.0, 0.0)
    cp = ContactParams(mode, k_pre, rng.uniform(1e-6, 3e-6, n_c), rng.uniform(1e-8, 5e-8, n_c),
                       rng.uniform(1e-10, 1e-9, n_c), rng.uniform(1e-7, 1e-6, n_c), rng.uniform(1e-10, 1e-9, (n_c, 2)),
                       rng.uniform(0.1, 0.4, n_c), force_clamp, clamp_force)
    state = TangentialState(rng.normal(0.0, 200.0, (n_c, 2)), rng.normal(0.0, 1e-6, (n_c, 2)),
                            rng.normal(0.0, 200.0, (n_c, 2)))
    return cp, state


@pytest.mark.parametrize("mode", [0, 1, 2, 3])
def test_contact_forces_match_reference(mode):
    rng = np.random.default_rng(10 + mode)
    n_c = 7
    cp, state = contact_setup(rng, n_c, mode)
    d_prev = rng.normal(0.0, 1e-6, 3 * n_c)
    d = d_prev + rng.normal(0.0, 2e-6, 3 * n_c)
    d[2] = 1e-5  # a separated contact
    d[5] = cp.delta[1]  # exactly at the separation point
    out = _contact_forces_against_reference(d, d_prev, cp, state)
    assert out.p[0] == 0.0 and out.p[1] == 0.0 and np.any(out.slip > 0)


@pytest.mark.parametrize("mode", [0, 1])
def test_integrate_contact_nonlinear_matches_reference(mode):
    rng = np.random.default_rng(20 + mode)
    n_c = 4
    cp, _ = contact_setup(rng, n_c, mode)
    cp = cp._replace(delta=np.full(n_c, 2e-6), force_clamp=np.zeros(n_c, np.bool_))
    wrench = rng.normal(0.0, 1.0, (6, 3 * n_c))
    m = np.diag([5.0, 5.0, 5.0, 0.02, 0.02, 0.02])
    k = 1e7 * (wrench @ wrench.T)
    c = 1e-5 * k + 10.0 * m
    dt = 0.05 * 2 / np.sqrt(np.max(scipy.linalg.eigh(k, m, eigvals_only=True)))
    lhs = m + 0.5 * dt * c
    state0 = TangentialState(np.zeros((n_c, 2)), np.zeros((n_c, 2)), np.zeros((n_c, 2)))
    p0 = np.zeros(n_c)
    x0 = ContactOutput(np.zeros(3 * n_c), np.zeros(3 * n_c), np.zeros(n_c), p0)
    contact_forces(np.zeros(3 * n_c), np.zeros(3 * n_c), cp, TangentialState(*(s.copy() for s in state0)), x0)
    system = NonlinearSystem(np.linalg.solve(lhs, m - 0.5 * dt * c), dt * np.linalg.inv(lhs), wrench,
                             rng.normal(0.0, 10.0, (6, 3 * n_c)), rng.normal(0.0, 3000.0, (7, 6)), -wrench @ x0.x)
    stepping = NonlinearStepping(300, 100, 50, 1, dt)
    hist_q, hist_x, min_p, max_p, slip, sep, mean_q = integrate_contact_nonlinear(system, stepping, cp, state0, p0)
    assert np.any(slip > 0) and (mode == 0 or np.any(sep > 0))  # the runs slip (and separate)
    ref_q, ref_x = integrate_contact_nonlinear_reference(system, stepping, cp, state0)
    assert rel_err(hist_q, ref_q) < 1e-9
    assert rel_err(hist_x, ref_x) < 1e-9
    np.testing.assert_allclose(min_p, ref_x[:, :, 2].reshape(3, 100, n_c).min(axis=1), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(max_p, ref_x[:, :, 2].reshape(3, 100, n_c).max(axis=1), rtol=1e-9)
    np.testing.assert_allclose(mean_q, ref_q.reshape(3, 100, 6).mean(axis=1), rtol=1e-9,
                               atol=1e-12 * np.abs(ref_q).max())


# --------------------------------------------------------------------------- chatter


@pytest.mark.parametrize("scale", [1e-3, 1.0, 30.0, 300.0])
def test_expm_matches_reference_and_scipy(scale):
    rng = np.random.default_rng(40)
    a = scale * rng.normal(0.0, 1.0, (9, 9)) / 3.0
    a -= 0.5 * scale * np.eye(9)  # keeps exp(a) of moderate size at large norms
    got = expm(a)
    assert rel_err(got, expm_reference(a)) < 1e-12  # the same formula (squarings amplify round-off)
    assert rel_err(got, scipy.linalg.expm(a)) < 1e-10
    assert rel_err(expm(np.zeros((4, 4))), np.eye(4)) < 1e-15


#: each chatter discretisation's map type: its compiled monodromy kernel and numpy reference
CHATTER_KERNELS = {SDMap: (monodromy, monodromy_reference), FDMap: (fd_monodromy, fd_monodromy_reference)}


@pytest.mark.parametrize("method", ["sd0", "fdm", "fdm1"])
def test_monodromy_matches_interval_product(method):
    """Each discretisation's compiled monodromy kernel equals the product of its per-interval
    maps (the numpy reference; for the full discretisation a dense solve instead of the
    Woodbury step, every column instead of the live ones), with intervals in and out of the cut."""
    from clampopt.checks.chatter import CHATTER_METHODS, MillingCut, ModalSystem, _at_speed, _structure

    osc = (0.5, 2 * 0.02 * np.sqrt(2e7 * 0.5), 2e7)
    system = ModalSystem.from_components(tool_x=osc, tool_y=osc, workpiece_freqs_hz=[900.0], workpiece_zetas=[0.03],
                                         workpiece_shapes=[[0.3], [-0.2]])
    cut = MillingCut.from_immersion(6e8, 2e8, 3, 0.4, down_milling=True)
    st = _structure(system)
    for rpm, m in ((6000.0, 20), (9000.0, 7), (3000.0, 41)):
        speed_map = _at_speed(CHATTER_METHODS.get(method), st, rpm, cut, m).speed_map
        assert np.any(~speed_map.engaged) and np.any(speed_map.engaged)
        kernel, reference = CHATTER_KERNELS[type(speed_map)]
        for depth in (0.0, 2e-3):
            got = kernel(depth, speed_map)
            ref = reference(depth, speed_map)
            assert rel_err(got, ref) < 1e-10
        np.testing.assert_allclose(np.abs(np.linalg.eigvals(got)).max(), np.abs(np.linalg.eigvals(ref)).max(),
                                   rtol=1e-9)


# --------------------------------------------------------------------------- linear contact laws


def test_kernels_with_linear_laws_match_references():
    """Contacts with the linear laws (flat pad, measured spring: kappa = c0 = 0, docs/model.md
    Section 2.7) next to Hertz contacts: the statics centring kernels and the nonlinear
    contact-force kernel equal their numpy references; the linear contacts' normal force is
    ``(delta - d_z) / c_n`` until separation."""
    rng = np.random.default_rng(31)
    e = energy_params(rng, 5)
    linear = np.array([False, True, False, True, True])
    e = e._replace(kappa=np.where(linear, 0.0, e.kappa), c0=np.where(linear, 0.0, e.c0))
    grad, kkt = np.zeros(15), np.zeros((19, 19))
    x = interior_point(rng, e)
    v = centring_value(x, 10.0, e)
    assert abs(v - centring_value_reference(x, 10.0, e)) <= 1e-12 * abs(v)
    centring_derivatives(x, 10.0, e, grad, kkt)
    g_ref, h_ref = centring_derivatives_reference(x, 10.0, e)
    assert rel_err(grad, g_ref) < 1e-12 and rel_err(kkt[:15, :15], h_ref) < 1e-12

    n_c = 7
    cp, state = contact_setup(rng, n_c, 0)
    lin_c = np.array([False, True, True, False, True, False, False])
    cp = cp._replace(kappa=np.where(lin_c, 0.0, cp.kappa), c0=np.where(lin_c, 0.0, cp.c0))
    d_prev = rng.normal(0.0, 1e-7, 3 * n_c)
    d = d_prev + rng.normal(0.0, 2e-7, 3 * n_c)
    d[5] = cp.delta[1] + 1e-6  # a separated linear contact
    out = _contact_forces_against_reference(d, d_prev, cp, state)
    assert out.p[1] == 0.0
    for i in (2, 4):
        assert out.p[i] == pytest.approx((cp.delta[i] - d[3 * i + 2]) / cp.lin[i], rel=1e-14)


# --------------------------------------------------------------------------- in-process workpiece (dexel)


def random_segments(rng, n):
    """Lines and arcs (helical too) over a 60 mm square, tips between 5 and 10 mm."""
    out = []
    for _ in range(n):
        row = np.zeros(12)
        z0, z1 = rng.uniform(0.005, 0.010, 2)
        if rng.uniform() < 0.5:
            row[1:3], row[4:6] = rng.uniform(-0.03, 0.03, 2), rng.uniform(-0.03, 0.03, 2)
        else:
            row[0] = 1.0
            row[7:9], row[9] = rng.uniform(-0.01, 0.01, 2), rng.uniform(0.002, 0.02)
            row[10], row[11] = rng.uniform(-np.pi, np.pi), rng.choice([-1, 1]) * rng.uniform(0.2, 2 * np.pi)
            a1 = row[10] + row[11]
            row[1:3] = row[7:9] + row[9] * np.array([np.cos(row[10]), np.sin(row[10])])
            row[4:6] = row[7:9] + row[9] * np.array([np.cos(a1), np.sin(a1)])
        row[3], row[6] = z0, z1
        out.append(row)
    return np.array(out)


def test_cover_height_matches_sampled_reference():
    from clampopt.kernels.dexel import cover_height, cover_height_reference

    rng = np.random.default_rng(7)
    radius = 0.006
    for seg in random_segments(rng, 40):
        q = rng.uniform(-0.04, 0.04, (60, 2))
        ref = cover_height_reference(seg, q[:, 0], q[:, 1], radius)
        got = np.array([cover_height(seg, x, y, radius) for x, y in q])
        both = np.isfinite(ref) & np.isfinite(got)
        # the reference samples 4001 parameters: it can miss a cover thinner than a sample
        assert np.mean(np.isfinite(ref) == np.isfinite(got)) > 0.97
        dz = abs(seg[6] - seg[3])
        np.testing.assert_allclose(got[both], ref[both], atol=dz / 4000 * 2 + 1e-15)


def test_remove_segment_matches_reference_and_its_moments():
    from clampopt.kernels.dexel import remove_segment, remove_segment_reference

    rng = np.random.default_rng(8)
    grid = np.array([-0.04, -0.035, 0.0011, 0.0013, 0.0])
    height = rng.uniform(0.006, 0.012, (73, 54))
    for seg in random_segments(rng, 6):
        ref_h, ref_m = remove_segment_reference(height, tuple(grid), seg, 0.006)
        got_h = height.copy()
        mom = np.zeros(13)
        remove_segment(got_h, grid, seg, 0.006, mom)
        changed = (ref_h != height) | (got_h != height)
        # same cells lowered, to the sampled reference's precision in height
        assert np.mean((ref_h != height) == (got_h != height)) > 0.99
        np.testing.assert_allclose(got_h[changed & (ref_h != height) & (got_h != height)],
                                   ref_h[changed & (ref_h != height) & (got_h != height)], atol=5e-6)
        # the moments of what was removed are those of the columns' boxes (numpy of the kernel's heights)
        xc = grid[0] + (np.arange(height.shape[0]) + 0.5) * grid[2]
        yc = grid[1] + (np.arange(height.shape[1]) + 0.5) * grid[3]
        gx, gy = np.meshgrid(xc, yc, indexing="ij")
        dz = height - got_h
        assert mom[0] == pytest.approx(np.sum(dz) * grid[2] * grid[3], rel=1e-12)
        assert mom[1] == pytest.approx(np.sum(dz * gx) * grid[2] * grid[3], rel=1e-10, abs=1e-18)
        assert mom[3] == pytest.approx(np.sum((height**2 - got_h**2) / 2) * grid[2] * grid[3], rel=1e-12)
        height = got_h


def test_engagement_matches_brute_force_reference():
    from clampopt.kernels.dexel import engagement, engagement_reference
    from clampopt.model.geometry import Box
    from clampopt.toolpath.engagement import SegmentIndex, point_and_tangent, sub_segment
    from clampopt.toolpath.source import pass_frame_rows

    rng = np.random.default_rng(9)
    block = Box(np.array([-0.05, -0.05, 0.0]), np.array([0.05, 0.05, 0.012]))
    segs = random_segments(rng, 25)
    radius = 0.006
    index = SegmentIndex.build(segs, block, radius, bucket_m=0.007)
    box = np.array([-0.05, -0.05, 0.05, 0.05, 0.0])
    checked = 0
    for k in range(5, 17):  # 12 positions (20 until issue 29: the reference's 3601 angles are slow)
        u = float(rng.uniform(0.1, 0.9))
        seg = segs[k]
        extra = sub_segment(seg, 0.0, u)
        tip, t = point_and_tangent(seg, u)
        if np.linalg.norm(t) == 0:
            continue
        frame = pass_frame_rows(t, bool(rng.uniform() < 0.5))
        arcs = np.zeros((16, 2))
        n, depth = engagement(tip, frame[0, :2].copy(), frame[1, :2].copy(), segs, k, extra, index.bucket_start,
                              index.bucket_items, index.index, radius, 0.012, box, 361, 1e-6, arcs)
        ref_arcs, ref_depth = engagement_reference(tip, frame[0], frame[1], segs, k, extra, radius, 0.012, box,
                                                   n_angles=3601, min_depth=1e-6)
        wide = ref_arcs[(ref_arcs[:, 1] - ref_arcs[:, 0]) > np.radians(1.0)] if ref_arcs.size else ref_arcs
        got = arcs[:n]
        got_wide = got[(got[:, 1] - got[:, 0]) > np.radians(1.0)]
        assert got_wide.shape == wide.shape
        np.testing.assert_allclose(got_wide, wide, atol=np.radians(0.3))
        assert depth == pytest.approx(ref_depth, abs=2e-5)
        checked += 1
    assert checked >= 8
