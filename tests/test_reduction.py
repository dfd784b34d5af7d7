"""The Craig-Bampton reduction of the FE workpiece (clampopt.fe.reduction) against the full FE
model it reduces and against closed forms: exact statics at any contact stiffness (the
Woodbury argument of the module docstring), exact rigid-body mass and inertia (a box's closed
form), Rayleigh-Ritz upper bounds converging on the full model's frequencies, and the
frequency response at the cutting point. Coarse mesh (50 mm elements, 10 mm patches)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from clampopt.fe import mesh as fe
from clampopt.fe.reduction import point_coupling, reduce_workpiece
from clampopt.fe.workpiece import contact_spring_matrix, flexible_modes, flexible_workpiece
from clampopt.model.response import pass_setup

H, HALF = 0.05, 0.010


@pytest.fixture(scope="module")
def work(pocket):
    return flexible_workpiece(pocket, 1, element_size_m=H, patch_half_size_m=HALF)


@pytest.fixture(scope="module")
def cut_points(pocket):
    return pass_setup(pocket, 1, spacing_m=0.1).tool_position_m


@pytest.fixture(scope="module")
def reduced(work, cut_points):
    return reduce_workpiece(work, 12, cut_points)


@pytest.fixture(scope="module")
def springs(pocket):
    """Contact springs of the order the Hertz laws give at kN preloads, different per contact
    and per direction (the reduction must not depend on them)."""
    rng = np.random.default_rng(7)
    return 10.0 ** rng.uniform(7.5, 9.0, size=(pocket.fixture.n_contacts, 3))


def _full_solver(work, a):
    """``b -> a^-1 b`` on the full mesh (nested-dissection ordering)."""
    return fe._spd_solver(a, work.mesh.points_m)


def test_statics_exact_at_any_contact_stiffness(pocket, work, reduced, cut_points, springs):
    """u_b and the cutting point's displacement under a unit force at an enriched cutting
    point, and under a unit force at a contact, equal the full sparse solve to round-off, for
    springs the reduction never saw (two sets, three orders of magnitude apart)."""
    frames = pocket.fixture.frames
    t = sp.vstack(list(work.couplings)).tocsr()
    for k in (springs, springs * 1e-3):
        kr = reduced.system_stiffness(frames, k)
        solve = _full_solver(work, work.stiffness + contact_spring_matrix(work, frames, k))
        for p in (cut_points[0], cut_points[len(cut_points) // 2]):
            tc = point_coupling(work.mesh, p)
            u = solve(tc.T.toarray())
            pm = reduced.point_map(p)
            q = np.linalg.solve(kr, pm.T)
            assert np.abs(q[:reduced.n_boundary] - t @ u).max() <= 1e-9 * np.abs(t @ u).max()
            assert np.abs(pm @ q - tc @ u).max() <= 1e-9 * np.abs(tc @ u).max()
        f = np.zeros(reduced.n_boundary)
        f[3 * 4 + 2] = 1.0  # a unit force at contact 4, along z
        u = solve(t.T @ f)
        q = np.linalg.solve(kr, np.r_[f, np.zeros(reduced.size - reduced.n_boundary)])
        assert np.abs(q[:reduced.n_boundary] - t @ u).max() <= 1e-9 * np.abs(t @ u).max()


def test_rigid_body_motion_exact(pocket, work, reduced):
    """The six rigid-body motions lie in the reduced space: no strain energy, and the reduced
    mass matrix gives the block's mass and its inertia about the centre of mass in closed form
    (m (b^2 + c^2) / 12, ...: pass 1 has nothing removed, so the mesh is the whole block)."""
    lo, hi = pocket.workpiece.block.lower_m, pocket.workpiece.block.upper_m
    centre, size = (lo + hi) / 2, hi - lo
    rb = reduced.rigid_body_coordinates(centre)
    assert np.abs(reduced.stiffness @ rb).max() <= 1e-12 * np.abs(reduced.stiffness).max()
    m6 = rb.T @ reduced.mass @ rb
    mass = pocket.material.density_kg_per_m3 * np.prod(size)
    inertia = mass / 12 * np.array([size[1] ** 2 + size[2] ** 2, size[0] ** 2 + size[2] ** 2,
                                    size[0] ** 2 + size[1] ** 2])
    np.testing.assert_allclose(np.diag(m6)[:3], mass, rtol=1e-12)
    np.testing.assert_allclose(np.diag(m6)[3:], inertia, rtol=1e-12)
    off = m6 - np.diag(np.diag(m6))
    assert np.abs(off).max() <= 1e-10 * mass * np.abs(size).max() ** 2


def test_frequencies_converge_from_above_on_the_full_model(pocket, work, cut_points, springs):
    """Rayleigh-Ritz: every reduced frequency is an upper bound of the full model's, and the
    lowest 10 converge as interior modes are added; with 12 they are within 1 %."""
    frames = pocket.fixture.frames
    full = flexible_modes(work, frames, springs, pocket.damping, 10).frequencies_hz
    errors = []
    for n in (6, 12, 24):
        f, _ = reduce_workpiece(work, n, cut_points).modes(frames, springs, 10)
        assert np.all(f >= full * (1 - 1e-8))
        errors.append(np.max(f / full - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] <= 0.01


def test_cutting_point_receptance_matches_the_full_model(pocket, work, reduced, cut_points, springs):
    """H(w) at a cutting point, (K + K_c - w^2 M + i w beta (K + K_c)) u = T_cut^T F solved on the
    full mesh and on the reduced model, from the static limit to above the first modes (the
    workpiece's 'FRF at the cutting point' of the chatter check): within 1 % of its largest
    entry at each frequency up to half the highest mode the reduction retains (above it the
    truncated modes' dynamics are missing; the decision asks for modes well above the
    frequencies the cut excites, docs/model.md 4.5)."""
    frames = pocket.fixture.frames
    p = cut_points[1]
    tc = point_coupling(work.mesh, p)
    kk = (work.stiffness + contact_spring_matrix(work, frames, springs)).tocsc()
    beta = 2e-6  # stiffness-proportional damping, the same on both models
    kr = reduced.system_stiffness(frames, springs)
    pm = reduced.point_map(p)
    f_red, _ = reduced.modes(frames, springs, 12)
    top = 0.5 * reduced.highest_retained_hz
    for f_hz in np.r_[0.0, 0.5 * f_red[0], 0.5 * (f_red[5] + f_red[6]), top]:
        w = 2 * np.pi * f_hz
        a = (kk * (1 + 1j * w * beta) - w**2 * work.mass).tocsc()
        h_full = tc @ _full_solver(work, a)(tc.T.toarray().astype(complex))
        h_red = pm @ np.linalg.solve(kr * (1 + 1j * w * beta) - w**2 * reduced.mass, pm.T)
        assert np.abs(h_red - h_full).max() <= 0.01 * np.abs(h_full).max(), f_hz


def test_flexible_statics_equal_the_linear_fe_solution(pocket, work, reduced):
    """Minimum complementary energy with the reduced workpiece's compliance (docs/model.md 3.5)
    against the displacement solution of the full mesh on the same springs, a second method:
    linear contact laws (tangential springs soft enough that every locator stays in
    compression and inside its friction cone, so the unilateral problem is the linear one),
    clamps as prescribed normal forces with tangential springs, weight as a body load. Equal to
    the barrier's tolerance; the rigid workpiece's statics differ by about 1 %."""
    import dataclasses

    from clampopt.model.statics import solve_static, static_problem

    fx, g = pocket.fixture, pocket.gravity_m_per_s2
    n_c, nl = fx.n_contacts, fx.n_locators
    c_t, c_n = 1e-7, 1e-9
    laws = dataclasses.replace(
        fx.laws, normal_power_compliance=np.zeros(n_c), tangential_power_compliance=np.zeros(n_c),
        normal_linear_compliance_m_per_n=np.full(n_c, c_n), tangential_linear_compliance_m_per_n=np.full((n_c, 2), c_t),
        friction_coefficient=np.full(n_c, 5.0), workpiece_stiffness_n_per_m=np.full((n_c, 3), np.inf))
    rigid = static_problem(fx.with_laws(laws), pass_setup(pocket, 1, spacing_m=0.1).masses[0], g)
    c_mat, c_lin = reduced.static_compliance(fx.frames, g)
    flexible = dataclasses.replace(rigid, workpiece_compliance_m_per_n=c_mat, workpiece_weight_displacement_m=c_lin)
    forces = np.array([3000.0, 6000.0])
    # the full mesh: K u = sum_i T_i^T R_i^T x_i + b, x_i = -diag(k_i) R_i T_i u (a clamp: P = F_c)
    stiff = [np.array([1 / c_t, 1 / c_t, 1 / c_n if i < nl else 0.0]) for i in range(n_c)]
    a = work.stiffness.copy()
    rhs = np.zeros(work.n_dof)
    rhs[2::3] = -g
    rhs = work.mass @ rhs
    for i, (t, r) in enumerate(zip(work.couplings, fx.frames)):
        a = a + t.T @ sp.csr_matrix(r.T @ np.diag(stiff[i]) @ r) @ t
        if i >= nl:
            rhs += t.T @ (r.T @ np.array([0.0, 0.0, forces[i - nl]]))
    u = _full_solver(work, a)(rhs)
    x_fe = np.array([-stiff[i] * (r @ (t @ u)) for i, (t, r) in enumerate(zip(work.couplings, fx.frames))])
    x_fe[nl:, 2] = forces
    assert x_fe[:nl, 2].min() > 100.0  # every locator in compression: the linear problem is the unilateral one
    x_flex = solve_static(flexible, forces).forces
    x_rigid = solve_static(rigid, forces).forces
    scale = np.abs(x_fe).max()
    assert np.abs(x_flex - x_fe).max() <= 1e-7 * scale
    assert np.abs(x_rigid - x_fe).max() >= 1e-3 * scale  # the workpiece's compliance matters
