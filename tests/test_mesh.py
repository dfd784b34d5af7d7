"""Tests of clampopt.mesh against independent physics (beam theory, Boussinesq, exact mass).

Material: steel, E = 210 GPa, nu = 0.3, rho = 7850 kg/m^3 (SI units throughout).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

try:
    from clampopt.fe import mesh as fe
except ImportError:  # running from a bare checkout without an install
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from clampopt.fe import mesh as fe

E_PA, NU, RHO = 210e9, 0.3, 7850.0

# Cantilever: L = 200 mm, 20 x 20 mm square section, 20 x 2 x 2 cube elements (567 DOF).
L_M, H_M, SIZE_M = 0.2, 0.02, 0.01
I_M4, A_M2 = H_M**4 / 12, H_M**2


@pytest.fixture(scope="module")
def cantilever():
    mesh = fe.box_mesh((0, 0, 0), (L_M, H_M, H_M), SIZE_M)
    clamped = fe.node_dofs(np.flatnonzero(mesh.points_m[:, 0] < 1e-12)).ravel()
    free = np.setdiff1d(np.arange(mesh.n_dof), clamped)
    stiff = {inc: fe.assemble_stiffness(mesh, E_PA, NU, incompatible_modes=inc)[free][:, free]
             for inc in (True, False)}
    mass = fe.assemble_mass(mesh, RHO)[free][:, free]
    return mesh, free, stiff, mass


def test_cantilever_first_bending_frequency(cantilever):
    """f1 = 1.875104^2 sqrt(EI/(rho A L^4))/(2 pi) (Euler-Bernoulli, clamped-free).

    At this mesh (2 elements through the depth) the incompatible-mode element is within
    ~0.1 %; the fully integrated trilinear hex shear-locks and is ~7 % too high (with one
    element through the depth: +24 % vs +0.1 %), hence ``incompatible_modes=True``.
    """
    _, _, stiff, mass = cantilever
    f_eb = 1.875104**2 * np.sqrt(E_PA * I_M4 / (RHO * A_M2 * L_M**4)) / (2 * np.pi)
    err = {inc: fe.modes(stiff[inc], mass, 1).frequencies_hz[0] / f_eb - 1 for inc in stiff}
    assert abs(err[True]) < 0.03
    assert err[False] > 0.05 and err[False] > 10 * abs(err[True])


def test_cantilever_tip_deflection(cantilever):
    """Tip load P spread over the end face by the distributing coupling: w = P L^3/(3 E I)."""
    mesh, free, stiff, _ = cantilever
    nodes, w = fe.patch_coupling(mesh, (L_M, H_M / 2, H_M / 2), (-1, 0, 0), H_M / 2)
    assert len(nodes) == 9  # the whole 3 x 3-node end face
    t = fe.coupling_matrix(mesh.n_dof, nodes, w)
    force_n = 1000.0
    w_eb = force_n * L_M**3 / (3 * E_PA * I_M4)
    ratio = {}
    for inc in stiff:
        u = np.zeros(mesh.n_dof)
        u[free] = spla.spsolve(stiff[inc].tocsc(), (t.T @ np.array([0, 0, force_n]))[free])
        ratio[inc] = (t @ u)[2] / w_eb
    assert abs(ratio[True] - 1) < 0.03
    assert ratio[False] < 0.9  # locking: fully integrated element > 10 % too stiff


def test_free_free_block_rigid_body_modes():
    mesh = fe.box_mesh((0, 0, 0), (0.1, 0.06, 0.04), 0.01)
    k = fe.assemble_stiffness(mesh, E_PA, NU)
    m = fe.assemble_mass(mesh, RHO)
    res = fe.modes(k, m, 8, points_m=mesh.points_m)
    f_hz, phi = res.frequencies_hz, res.shapes.T  # phi: (n_dof, K)
    assert np.all(np.diff(f_hz) >= 0)
    assert np.all(np.abs(f_hz[:6]) < 1e-3 * f_hz[6]) and f_hz[6] > 1e3
    np.testing.assert_allclose(phi.T @ (m @ phi), np.eye(8), atol=1e-8)
    kk = phi[:, 6:].T @ (k @ phi[:, 6:])
    np.testing.assert_allclose(kk, np.diag((2 * np.pi * f_hz[6:]) ** 2), rtol=1e-8, atol=1e-3)


def test_stiffness_symmetric_and_rigid_motions_free():
    mesh, _ = _distorted_mesh()
    for inc in (True, False):
        k = fe.assemble_stiffness(mesh, E_PA, NU, incompatible_modes=inc)
        assert k.shape == (mesh.n_dof, mesh.n_dof)
        assert abs(k - k.T).max() <= 1e-12 * abs(k).max()
        x = mesh.points_m
        rot = np.cross([0.3, -0.2, 1.0], x) + [1.0, 2.0, 3.0]  # rotation + translation
        assert np.abs(k @ rot.ravel()).max() < 1e-9 * abs(k).max() * np.abs(rot).max()


def _mass_sum_x(m: sp.csr_matrix) -> float:
    """Sum of M over all x-translation DOFs = total mass (rows of N sum to one)."""
    return m[0::3][:, 0::3].sum()


def test_mass_totals_and_remove_elements():
    lo, hi = np.array([0, 0, 0]), np.array([0.1, 0.06, 0.04])
    breaks = ((0.02, 0.07), (0.015, 0.045), (0.025,))
    mesh = fe.box_mesh(lo, hi, 0.007, breaks)
    for axis, b in enumerate(breaks):  # breaks are grid lines
        assert all(np.isclose(mesh.points_m[:, axis], v).any() for v in b)
    vol = np.prod(hi - lo)
    np.testing.assert_allclose(mesh.element_volumes_m3().sum(), vol, rtol=1e-12)
    np.testing.assert_allclose(_mass_sum_x(fe.assemble_mass(mesh, RHO)), RHO * vol, rtol=1e-12)

    pocket = ((0.02, 0.015, 0.025), (0.07, 0.045, 0.05))  # open pocket through the top face
    cut, old_to_new = fe.remove_elements(mesh, [pocket])
    vol_cut = vol - 0.05 * 0.03 * 0.015
    np.testing.assert_allclose(cut.element_volumes_m3().sum(), vol_cut, rtol=1e-12)
    m = fe.assemble_mass(cut, RHO)
    np.testing.assert_allclose(_mass_sum_x(m), RHO * vol_cut, rtol=1e-12)
    np.testing.assert_allclose(m[1::3][:, 1::3].sum(), RHO * vol_cut, rtol=1e-12)
    kept = old_to_new >= 0
    assert cut.n_nodes == kept.sum() and np.all(old_to_new[~kept] == -1)
    np.testing.assert_array_equal(cut.points_m, mesh.points_m[kept])
    inside = np.all((mesh.points_m > pocket[0]) & (mesh.points_m < pocket[1]), axis=1)
    top_open = inside | (np.all((mesh.points_m[:, :2] > pocket[0][:2])
                                & (mesh.points_m[:, :2] < pocket[1][:2]), axis=1)
                         & np.isclose(mesh.points_m[:, 2], 0.04))
    assert not kept[top_open].any()  # nodes strictly inside the pocket are dropped


def _distorted_mesh(seed: int = 0) -> tuple[fe.HexMesh, np.ndarray]:
    """3x3x3 elements on a 30 mm cube, every node moved randomly by up to 25 % of h.

    Returns the mesh and its 8 interior nodes.
    """
    mesh = fe.box_mesh((0, 0, 0), (0.03, 0.03, 0.03), 0.01)
    x = mesh.points_m
    interior = np.flatnonzero(np.all((x > 1e-3) & (x < 0.029), axis=1))
    rng = np.random.default_rng(seed)
    return fe.HexMesh(x + rng.uniform(-2.5e-3, 2.5e-3, x.shape), mesh.cells), interior


def test_patch_test_distorted_mesh():
    """u = G x (homogeneous strain): internal nodal forces K u vanish, energy is exact."""
    mesh, interior = _distorted_mesh()
    assert interior.size == 8
    grad = np.array([[1.0, 0.4, -0.3], [0.2, -0.7, 0.5], [0.6, 0.1, 0.9]]) * 1e-3
    u = (mesh.points_m @ grad.T).ravel()
    lam, mu = fe.lame_parameters(E_PA, NU)
    eps = 0.5 * (grad + grad.T)
    energy = 0.5 * (lam * np.trace(eps) ** 2 + 2 * mu * np.sum(eps * eps)) * \
        mesh.element_volumes_m3().sum()
    for inc in (True, False):
        f = fe.assemble_stiffness(mesh, E_PA, NU, incompatible_modes=inc) @ u
        scale = np.abs(f).max()
        assert np.abs(f[fe.node_dofs(interior)]).max() < 1e-10 * scale
        np.testing.assert_allclose(0.5 * u @ f, energy, rtol=1e-10)


def test_patch_coupling_weights_and_errors():
    mesh = fe.box_mesh((0, 0, 0), (0.06, 0.04, 0.03), 0.005)
    nodes, w = fe.patch_coupling(mesh, (0.03, 0.02, 0.03), (0, 0, -1), 0.005)  # top face
    assert len(nodes) == 9 and np.isclose(w.sum(), 1.0)
    np.testing.assert_allclose(mesh.points_m[nodes, 2], 0.03)
    rel = np.round((mesh.points_m[nodes, :2] - (0.03, 0.02)) / 0.005).astype(int)
    expected = {0: 1 / 4, 1: 1 / 8, 2: 1 / 16}  # trapezoidal: centre, edge, corner
    np.testing.assert_allclose(w, [expected[n] for n in np.abs(rel).sum(axis=1)], rtol=1e-12)
    # bigger patch: weights symmetric under the patch's mirror symmetries
    nodes, w = fe.patch_coupling(mesh, (0.03, 0.02, 0.03), (0, 0, -1), 0.0125)
    key = {tuple(np.round(p * 1e4).astype(int)): wi for p, wi in zip(mesh.points_m[nodes], w)}
    for (px, py, pz), wi in key.items():
        assert np.isclose(key[(600 - px, py, pz)], wi) and np.isclose(key[(px, 400 - py, pz)], wi)
    assert np.isclose(w.sum(), 1.0) and np.all(w > 0)
    # side face x = 0 (normal into the part is +x) and the bottom face are distinct faces
    nodes_x, _ = fe.patch_coupling(mesh, (0.0, 0.02, 0.015), (1, 0, 0), 0.005)
    np.testing.assert_allclose(mesh.points_m[nodes_x, 0], 0.0)
    with pytest.raises(ValueError, match="no boundary node"):
        fe.patch_coupling(mesh, (0.03, 0.02, 0.02), (0, 0, -1), 0.005)  # plane inside the part
    with pytest.raises(ValueError, match="no boundary node"):
        fe.patch_coupling(mesh, (0.03, 0.02, 0.03), (0, 0, 1), 0.005)  # wrong orientation
    t = fe.coupling_matrix(mesh.n_dof, nodes, w)
    assert t.shape == (3, mesh.n_dof)
    np.testing.assert_allclose(t @ np.tile([1.0, -2.0, 3.0], mesh.n_nodes), [1.0, -2.0, 3.0])


def _graded(h_m: float, n_fine: int, outer_m: float, ratio: float) -> np.ndarray:
    """0, h, ..., n_fine*h, then cells growing by ``ratio`` up to outer_m."""
    x, d = list(np.arange(n_fine + 1) * h_m), h_m
    while x[-1] < outer_m - 1e-12:
        d *= ratio
        x.append(min(outer_m, x[-1] + d))
    return np.array(x)


def test_local_stiffness_against_boussinesq_and_lagrange():
    """Normal stiffness of a uniformly loaded b x b square on a half-space (Boussinesq):
    mean displacement w = 0.946 (1 - nu^2) P/(E b)  ->  k = E b/(0.946 (1 - nu^2)).

    FE model: 160 x 160 x 80 mm block, 2.5 mm cells under the patch, graded outwards,
    held by four patches on its bottom face.  Tolerance 25 %: the finite block (bottom
    support at 80 mm) and the coarse resolution of the patch make the model ~10 % stiffer.
    """
    g = _graded(0.0025, 4, 0.08, 2.0)
    mesh = fe.grid_mesh(np.r_[-g[:0:-1], g], np.r_[-g[:0:-1], g], 0.08 - g[::-1])
    k = fe.assemble_stiffness(mesh, E_PA, NU)

    def contact(point, normal, half):
        return fe.coupling_matrix(mesh.n_dof, *fe.patch_coupling(mesh, point, normal, half))

    holds = [contact((sx * 0.04, sy * 0.04, 0.0), (0, 0, 1), 0.035) for sx in (-1, 1)
             for sy in (-1, 1)]
    frames = np.tile(np.eye(3), (5, 1, 1))
    k_normal = {}
    for b in (0.02, 0.01):
        ks = fe.workpiece_local_stiffness(k, [contact((0, 0, 0.08), (0, 0, -1), b / 2)] + holds,
                                          frames, points_m=mesh.points_m)
        assert ks.shape == (5, 3) and np.all(ks > 0)
        np.testing.assert_allclose(ks[0, 0], ks[0, 1], rtol=1e-6)  # x/y symmetry
        k_normal[b] = ks[0, 2]
        assert abs(ks[0, 2] / (E_PA * b / (0.946 * (1 - NU**2))) - 1) < 0.25
    assert k_normal[0.01] < 0.6 * k_normal[0.02]  # ~ proportional to b


def test_local_stiffness_matches_direct_lagrange_solve():
    """Rigid holding == Lagrange multipliers T_j u = 0; penalty springs are softer."""
    mesh = fe.box_mesh((0, 0, 0), (0.08, 0.05, 0.03), 0.01)
    k = fe.assemble_stiffness(mesh, 70e9, 0.33)
    pts = [((0.04, 0.025, 0.03), (0, 0, -1)), ((0.01, 0.01, 0.0), (0, 0, 1)),
           ((0.07, 0.01, 0.0), (0, 0, 1)), ((0.04, 0.04, 0.0), (0, 0, 1)),
           ((0.0, 0.025, 0.015), (1, 0, 0))]
    ts = [fe.coupling_matrix(mesh.n_dof, *fe.patch_coupling(mesh, p, n, 0.01)) for p, n in pts]
    rot = np.array([[np.cos(0.3), np.sin(0.3), 0], [-np.sin(0.3), np.cos(0.3), 0], [0, 0, 1]])
    frames = np.stack([np.eye(3), rot, np.eye(3), rot.T, np.eye(3)])
    got = fe.workpiece_local_stiffness(k, ts, frames)
    assert np.allclose(got, fe.workpiece_local_stiffness(k, ts, frames, points_m=mesh.points_m),
                       rtol=1e-8)
    for i in (0, 4):
        c = sp.vstack([t for j, t in enumerate(ts) if j != i])
        kkt = sp.bmat([[k, c.T], [c, None]], format="csc")
        for d in range(3):
            rhs = np.r_[ts[i].T @ frames[i, d], np.zeros(c.shape[0])]
            u = spla.spsolve(kkt, rhs)[: mesh.n_dof]
            np.testing.assert_allclose(got[i, d], 1 / (frames[i, d] @ (ts[i] @ u)), rtol=1e-6)
    # one held patch on the same vertical line: only the axial direction is restrained
    two = fe.workpiece_local_stiffness(k, [ts[0], fe.coupling_matrix(mesh.n_dof, *fe.patch_coupling(
        mesh, (0.04, 0.025, 0.0), (0, 0, 1), 0.01))], np.tile(np.eye(3), (2, 1, 1)))
    assert np.all(two[:, :2] < 1e-6 * two[:, 2:]) and np.all(two[:, 2] > 1e8)
    soft = fe.workpiece_local_stiffness(k, ts, frames, penalty_n_per_m=1e8)
    stiff = fe.workpiece_local_stiffness(k, ts, frames, penalty_n_per_m=1e15)
    assert np.all(soft < got) and np.allclose(stiff, got, rtol=1e-4)


def test_box_mesh_grid_lines():
    mesh = fe.box_mesh((0, 0, 0), (0.1, 0.01, 0.01), 0.03, ((0.05, 0.0, 0.2, 0.05), (), ()))
    xs = np.unique(mesh.points_m[:, 0])
    # [0, 0.05] and [0.05, 0.1] each split into ceil(0.05/0.03) = 2 elements
    np.testing.assert_allclose(xs, [0, 0.025, 0.05, 0.075, 0.1])
    assert mesh.n_elements == 4 and mesh.n_dof == 3 * 5 * 2 * 2
    np.testing.assert_allclose(mesh.element_centroids_m()[0], [0.0125, 0.005, 0.005])
    np.testing.assert_allclose(mesh.element_volumes_m3(), 0.025 * 0.01 * 0.01)
    with pytest.raises(ValueError):
        fe.box_mesh((0, 0, 0), (0.1, 0.0, 0.01), 0.01)
