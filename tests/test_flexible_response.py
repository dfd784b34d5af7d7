"""Steady forced response of the flexible (FE) workpiece by modal superposition
(clampopt.flexible_response), on a coarse mesh (50 mm elements, 10 mm patches)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from clampopt.fe import mesh as fe
from clampopt.io.config import modified
from clampopt.fe.workpiece import contact_spring_matrix
from clampopt.fe.response import (cutting_coupling, flexible_pass_model,
                                        flexible_steady_response)
from clampopt.model.modal import fe_workpiece_stiffness
from clampopt.model.response import pass_dynamics, pass_setup, steady_response

H, HALF = 0.05, 0.010
FORCES = [6830.0, 4330.0]


@pytest.fixture(scope="module")
def setup(pocket):
    return pass_setup(pocket, 1, spacing_m=0.1)


@pytest.fixture(scope="module")
def model(pocket, setup):
    return flexible_pass_model(pocket, setup, FORCES, element_size_m=H, patch_half_size_m=HALF)


@pytest.fixture(scope="module")
def response(setup, model):
    return flexible_steady_response(setup, model)


@pytest.fixture(scope="module")
def rigid(pocket, model):
    """Rigid route with the FE-derived workpiece local stiffness k_w in series."""
    kw, _ = fe_workpiece_stiffness(pocket, 1, H, HALF)
    laws = pocket.fixture.laws.with_workpiece_stiffness(kw)
    case = dataclasses.replace(pocket, fixture=pocket.fixture.with_laws(laws))
    setup = pass_setup(case, 1, spacing_m=0.1)
    dyn = pass_dynamics(case, setup, FORCES)
    return setup, dyn, steady_response(setup, dyn), steady_response(setup, dyn, quasi_static=True)


def test_cutting_coupling_interpolates_and_projects(model):
    mesh = model.work.mesh
    e = mesh.cells[len(mesh.cells) // 2]
    lo, hi = mesh.points_m[e].min(0), mesh.points_m[e].max(0)
    p = lo + np.array([0.2, 0.5, 0.9]) * (hi - lo)
    nodes, w, off = cutting_coupling(mesh, p)
    assert off == 0.0 and w.sum() == pytest.approx(1.0) and np.all(w >= 0)
    np.testing.assert_allclose(w @ mesh.points_m[nodes], p, atol=1e-12)
    outside = mesh.points_m.max(0) + np.array([0.0, 0.0, 0.003])
    nodes, w, off = cutting_coupling(mesh, outside)
    assert off == pytest.approx(0.003) and w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(w @ mesh.points_m[nodes], mesh.points_m.max(0), atol=1e-12)


def test_shapes_and_model_data(setup, model, response):
    n_pos, n_t, n_c, k = setup.n_positions, len(setup.time_s), len(model.work.couplings), model.n_modes
    assert model.cut_modal.shape == (n_pos, k, 3)
    assert model.contact_modal.shape == (n_c, 3, k)
    assert response.contact_displacement_m.shape == (n_pos, n_t, n_c, 3)
    assert response.contact_force_n.shape == (n_pos, n_t, n_c, 3)
    assert response.modal_displacement.shape == (n_pos, n_t, k)
    np.testing.assert_allclose(model.cut_weights.sum(1), 1.0)
    # static part of the contact forces is the k_w = inf statics
    mean = response.contact_force_n.mean(axis=1)
    mean_d = response.contact_displacement_m.mean(axis=1)
    np.testing.assert_allclose(mean, model.static.forces - model.contact_stiffness_n_per_m * mean_d, atol=1e-6)


def test_massive_block_matches_rigid_route(model, response, rigid):
    """The block is massive: its first six modes are rigid-body-like and the contact response
    must match the rigid model carrying the FE k_w in series.

    * peak normal contact displacement, each route's own definition (flexible: spring
      deflection; rigid: total approach incl. k_w): within 6 % (measured <= 5.3 %);
    * quasi-static dynamic contact forces (the stiffness alone): within 2.5 %;
    * dynamic contact forces at 2500 rpm: within 8 %. The 2nd tooth harmonic (333 Hz) lies
      just above the first two modes (314/319 Hz flexible, 312/316 Hz rigid, 5 % damping),
      where the ~1 % frequency offset between the models changes the amplification by ~7 %.
    """
    _, dyn, rr, rq = rigid
    dn_f = np.abs(response.contact_displacement_m[..., 2]).max(axis=1)
    dn_r = np.abs(rr.contact_displacement_m[..., 2]).max(axis=1)
    np.testing.assert_allclose(dn_f, dn_r, rtol=0.06)

    kf, kr = model.contact_stiffness_n_per_m[None, None], dyn.contact_stiffness_n_per_m[:, None]
    pf = np.abs(kf * response.contact_displacement_m)[..., 2].max(axis=1)
    pr = np.abs(kr * rr.contact_displacement_m)[..., 2].max(axis=1)
    np.testing.assert_allclose(pf, pr, rtol=0.08)


def test_quasi_static_forces_match_rigid_route(pocket, model, rigid):
    slow = modified(pocket, {"cutting": {"spindle_speed_rpm": 10, "feed_rate_mm_per_s": 0.4}})
    s = pass_setup(slow, 1, spacing_m=0.1)
    # same coupling/mesh/springs, only the spindle speed changes: reuse the model
    rs = flexible_steady_response(s, model)
    _, dyn, _, rq = rigid
    pf = np.abs(model.contact_stiffness_n_per_m * rs.contact_displacement_m)[..., 2].max(axis=1)
    pr = np.abs(dyn.contact_stiffness_n_per_m[:, None] * rq.contact_displacement_m)[..., 2].max(axis=1)
    # the 10 rpm kinematic force is the 2500 rpm one (same feed per tooth) on a slower clock;
    # the two models agree to the workpiece's compliance the rigid route's k_w leaves out:
    # 2.54 % at worst with two elements through the pocket's 50 mm walls (wall_elements), under
    # 2.5 % with one
    np.testing.assert_allclose(pf, pr, rtol=0.03)


@pytest.mark.slow
def test_static_limit_equals_full_fe_solution(pocket):
    """At 10 rpm (tooth frequency 0.67 Hz, first mode 314 Hz) the response is the static FE
    solution for the instantaneous cutting force (independent sparse solve) within 1 %."""
    slow = modified(pocket, {"cutting": {"spindle_speed_rpm": 10, "feed_rate_mm_per_s": 0.4}})
    s = pass_setup(slow, 1, spacing_m=0.1)
    m = flexible_pass_model(slow, s, FORCES, element_size_m=H, patch_half_size_m=HALF)
    r = flexible_steady_response(s, m)
    work, frames = m.work, slow.fixture.frames
    a = (work.stiffness + contact_spring_matrix(work, frames, m.contact_stiffness_n_per_m)).tocsc()
    n_t = len(s.time_s)
    instants = [n_t // 16, n_t // 5, n_t // 2, (7 * n_t) // 8]
    for p in (0, s.n_positions - 1):
        t_cut = fe.coupling_matrix(work.n_dof, m.cut_nodes[p], m.cut_weights[p])
        rhs = (t_cut.T @ s.force_n[instants].T)  # (n_dof, n_inst)
        u = spla.spsolve(a, rhs)
        d = np.stack([(r_i @ (t_i @ u)).T for t_i, r_i in zip(work.couplings, frames)], axis=1)  # (n_inst, n_c, 3)
        ref_scale = np.abs(d).max()
        err = np.abs(r.contact_displacement_m[p, instants] - d).max() / ref_scale
        assert err < 0.01, err
        u_cut = (t_cut @ u).T
        err_cut = np.abs(r.cut_displacement_m[p, instants] - u_cut).max() / np.abs(u_cut).max()
        assert err_cut < 0.01, err_cut


@pytest.mark.slow
def test_mode_count_convergence(pocket, setup, model, response):
    m24 = flexible_pass_model(pocket, setup, FORCES, n_modes=24, element_size_m=H, patch_half_size_m=HALF)
    r24 = flexible_steady_response(setup, m24)
    a = np.abs(response.contact_displacement_m[..., 2]).max(axis=1)
    b = np.abs(r24.contact_displacement_m[..., 2]).max(axis=1)
    np.testing.assert_allclose(a, b, rtol=0.01)
    fa = response.contact_force_n[..., 2]
    fb = r24.contact_force_n[..., 2]
    assert np.abs(fa - fb).max() < 0.01 * np.abs(fb - fb.mean(axis=1, keepdims=True)).max()


def test_static_correction_options(setup, model, response):
    mean_only = flexible_steady_response(setup, model, "mean")
    none = flexible_steady_response(setup, model, "none")
    # harmonic 0: "mean" and "all" use the exact static solution
    np.testing.assert_allclose(mean_only.contact_displacement_m.mean(1), response.contact_displacement_m.mean(1),
                               rtol=1e-9, atol=1e-15)
    assert not np.allclose(none.contact_displacement_m.mean(1), response.contact_displacement_m.mean(1),
                           rtol=1e-6, atol=0)
    with pytest.raises(ValueError):
        flexible_steady_response(setup, model, "bogus")
