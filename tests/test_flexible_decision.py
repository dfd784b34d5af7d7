"""The decision on the reduced FE workpiece (clampopt.fe.decision, docs/model.md 4.5), on a
coarse mesh (50 mm elements): its pass response against a direct frequency-response solve of
the full mesh (a second method), its rigid limit against the rigid-body decision, the density
scaling against a fresh reduction, and the bad input it refuses."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
import yaml

from clampopt.checks.stability import PassEvaluator
from clampopt.cli import main
from clampopt.fe import mesh as fe
from clampopt.fe.decision import engaged_points, reduced_workpiece, rigid_laws_case
from clampopt.fe.reduction import point_coupling, reduce_workpiece
from clampopt.fe.workpiece import contact_spring_matrix, flexible_workpiece
from clampopt.io.config import modified
from clampopt.model.response import harmonic_response, pass_dynamics, pass_setup, point_map, static_along_pass

FORCES = np.array([7845.0, 15316.0])


@pytest.fixture(scope="module")
def setup(flex_setup):
    return flex_setup  # the coarse flexible pocket (tests/conftest.py)


@pytest.mark.slow
def test_pass_response_matches_a_direct_solve_of_the_full_mesh(flex, setup):
    """Harmonic response of the reduced workpiece on the contact springs at the candidate's
    preloads (the fast checks' and the chatter check's model) against the full mesh solved
    directly, ``(K + K_c - w^2 M + i w C) u = T_cut^T F_h`` with the same Rayleigh damping, at
    harmonics up to half the highest retained mode (the mean; 1 kHz; the one nearest the
    lowest workpiece mode; the highest below the half) at the first cutting point, the highest
    at the last: the contact deflections and the cutting-point displacement within 1 % (measured
    0.98 % at 0.49 of the highest retained mode, 1e-4 at 1 kHz). The mean is exact (the cutting
    points enrich the basis): 1e-8. Both on the mesh of the pass start (the reduced mass
    without the removal update along the pass, which the rigid-limit test covers)."""
    n_r = setup.workpiece.size
    setup = dataclasses.replace(setup, mass_matrix=np.broadcast_to(setup.workpiece.mass, (setup.n_positions, n_r, n_r)))
    statics = static_along_pass(setup, FORCES)
    # Rayleigh damping on every mode in both (the reduction is what is tested here; the
    # strain-energy damping of the decision: test_modal_damping_follows_the_strain_energy)
    dyn = dataclasses.replace(pass_dynamics(flex, setup, FORCES, statics), workpiece_damping_ratio=None)
    qh = harmonic_response(setup, dyn)  # (n_pos, n_h, r)
    work = flexible_workpiece(rigid_laws_case(flex), 1)
    frames = flex.fixture.frames
    omega = setup.spindle_omega_rad_per_s * setup.harmonic_index
    below = np.flatnonzero(omega < 0.5 * 2 * np.pi * setup.workpiece.highest_retained_hz)
    assert below.size >= 10  # the band the cut excites most lies below the half
    first_mode = 2 * np.pi * setup.workpiece.interior_frequencies_hz[0]
    chosen = {0, int(np.argmin(np.abs(omega - 2 * np.pi * 1000.0))), int(below[-1]),
              int(below[np.argmin(np.abs(omega[below] - first_mode))])}
    n_c = flex.fixture.n_contacts
    last = setup.n_positions - 1
    for p, harmonics in ((0, sorted(chosen)), (last, [int(below[-1])])):  # the receptance along the pass
        k_tot = (work.stiffness + contact_spring_matrix(work, frames, dyn.contact_stiffness_n_per_m[p])).tocsc()
        c = flex.damping.alpha_per_s * work.mass + flex.damping.beta_s * k_tot
        t_cut = point_coupling(work.mesh, setup.workpiece.cut_points_m[p])  # (3, n_dof) where the force acts
        t_contact = np.vstack([frames[i] @ work.couplings[i] for i in range(n_c)])  # (3 n_c, n_dof) local
        for h in harmonics:
            f_h = np.fft.rfft(setup.position_force_n[p], axis=0)[setup.harmonic_index[h]] / len(setup.time_s)
            a = (k_tot - omega[h] ** 2 * work.mass + 1j * omega[h] * c).tocsc()
            f = t_cut.T @ f_h
            # nested-dissection LU without pivoting (3x faster than spsolve here), its answer
            # held to the residual of the equations it solves
            u = fe._spd_solver(a, work.mesh.points_m)(f.astype(complex))
            assert np.linalg.norm(a @ u - f) <= 1e-9 * np.linalg.norm(f)
            d_full, cut_full = t_contact @ u, t_cut @ u
            d_red = qh[p, h] @ setup.wrench[p]
            cut_red = setup.cut_point_map(p) @ qh[p, h]
            tol = 1e-8 if setup.harmonic_index[h] == 0 else 1e-2
            assert np.linalg.norm(d_red - d_full) <= tol * np.linalg.norm(d_full), (p, h)
            assert np.linalg.norm(cut_red - cut_full) <= tol * np.linalg.norm(cut_full), (p, h)


def test_rigid_limit_is_the_rigid_body_decision(flex):
    """Young's modulus x 1e4: the flexible decision's checks at every sampled position tend to
    the rigid body's on the same contact laws (k_w = inf: the mesh carries the workpiece's
    compliance) and the cutting force at the same point (the cutter's periphery), the mass
    matrix along the pass included (its rigid-body projection is the rigid model's at each
    position): lift-off, slip and restraint within 2e-4 (the residual
    is the workpiece's compliance, 1e-4 of the aluminium's), chatter's spectral radius within
    1e-4. At the real modulus they differ by tens of per cent (the test can fail)."""
    rigid_case = rigid_laws_case(modified(flex, {"workpiece": {"model": "rigid"}}))
    rs = pass_setup(rigid_case, 1)  # the cutting force where the flexible model applies it (engaged_points)
    pts = engaged_points(rigid_case, rs)
    arms = pts - np.array([m.center_of_mass_m for m in rs.masses])
    gen = np.einsum("pij,pti->ptj", point_map(arms), rs.position_force_n)
    harm = (np.fft.rfft(gen, axis=1) / gen.shape[1])[:, rs.harmonic_index]
    rs = dataclasses.replace(rs, tool_position_m=pts, generalized_force=gen, force_harmonics=harm)
    rigid = PassEvaluator(rigid_case, 1, "liftoff-restraint", setup=rs)(FORCES)
    mat = flex.material
    out = {}
    for scale in (1.0, 1e4):
        case = dataclasses.replace(flex, material=dataclasses.replace(mat, youngs_modulus_pa=mat.youngs_modulus_pa * scale))
        m = PassEvaluator(case, 1, "liftoff-restraint")(FORCES)
        out[scale] = max(np.abs(m.liftoff_ratio_along_pass / rigid.liftoff_ratio_along_pass - 1).max(),
                         np.abs(m.slip_ratio_along_pass / rigid.slip_ratio_along_pass - 1).max(),
                         np.abs(m.restraint_along_pass / rigid.restraint_along_pass - 1).max())
        if scale > 1:
            assert abs(m.chatter_spectral_radius - rigid.chatter_spectral_radius) <= 1e-4
    assert out[1e4] <= 2e-4
    assert out[1.0] >= 0.1


def test_density_scaling_equals_a_fresh_reduction(flex, setup):
    """The cached reduction at another density (K unchanged, M scaled) against a reduction
    built at that density: the same reduced mass invariants and eigenfrequencies on the
    contact springs (1e-9), the same interior frequencies."""
    red = setup.workpiece
    heavy = dataclasses.replace(flex, material=dataclasses.replace(flex.material, density_kg_per_m3=7850.0))
    scaled = reduced_workpiece(heavy, 1, setup.tool_position_m)
    fresh = reduce_workpiece(flexible_workpiece(rigid_laws_case(heavy), 1), flex.analysis.flexible.modes,
                             setup.tool_position_m)
    assert scaled.density_kg_per_m3 == fresh.density_kg_per_m3 == 7850.0
    np.testing.assert_allclose(scaled.interior_frequencies_hz, fresh.interior_frequencies_hz, rtol=1e-9)
    k_c = np.full((flex.fixture.n_contacts, 3), 1e8)
    f_s, f_f = (np.sqrt(scipy.linalg.eigh(w.system_stiffness(flex.fixture.frames, k_c), w.mass, eigvals_only=True))
                for w in (scaled, fresh))
    np.testing.assert_allclose(f_s[:20], f_f[:20], rtol=1e-9)
    np.testing.assert_allclose(scaled.highest_retained_hz * np.sqrt(7850.0 / red.density_kg_per_m3),
                               red.highest_retained_hz, rtol=1e-12)


def test_too_few_modes_for_the_excited_range_is_refused(tmp_path, pocket_dict, capsys):
    """A reduction that keeps the workpiece's modes only below the cutting-force harmonics the
    response keeps would decide without the modes the cut excites: exit 2, naming
    analysis.flexible.modes, before any result is written."""
    d = yaml.safe_load(yaml.safe_dump(pocket_dict))
    d["workpiece"]["model"] = "flexible"
    d["analysis"]["criterion"] = "liftoff-restraint"
    d["analysis"]["flexible"] = {"element_size_mm": 50, "patch_half_size_mm": 10, "modes": 3}
    cfg = tmp_path / "few.yaml"
    cfg.write_text(yaml.safe_dump(d))
    out = tmp_path / "few.h5"
    assert main(["stability", str(cfg), "--no-plots", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "analysis.flexible.modes = 3" in err and "Hz" in err and "Traceback" not in err, err
    assert not out.exists()


def test_thin_walls_get_their_elements_through_the_thickness():
    """configs/thin-wall.yaml (4 mm walls and floor, 8 mm elements): analysis.flexible.wall_elements
    = 2 puts a grid plane inside each wall and the floor, and the mesh's volume at the last
    pass is the part's (the deleted elements reproduce the removed material exactly)."""
    from clampopt.fe.workpiece import mesh_breaks
    from clampopt.io.config import load_config
    from tests.conftest import ROOT

    case = load_config(ROOT / "configs" / "thin-wall.yaml")
    n = case.workpiece.tool_path.n_passes
    work = flexible_workpiece(case, n)  # the frame at the start of its last pass
    h = case.analysis.flexible.element_size_m
    breaks = mesh_breaks(case, n, case.analysis.flexible.patch_half_size_m, h)
    for axis, (lo, hi) in ((0, (-0.080, -0.068)), (1, (-0.050, -0.046)), (1, (0.046, 0.050)), (2, (-0.020, -0.016))):
        inside = [b for b in breaks[axis] if lo + 1e-9 < b < hi - 1e-9]
        assert len(inside) >= 1, (axis, lo, hi)  # at least two elements through
    vol = work.mesh.element_volumes_m3().sum()
    block = case.workpiece.block
    removed = sum(np.prod(b.upper_m - b.lower_m) for b in case.workpiece.tool_path.removed_boxes(n))
    expected = np.prod(block.upper_m - block.lower_m) - removed
    assert vol == pytest.approx(expected, rel=1e-12)


def test_one_element_through_a_wall_and_a_contact_on_removed_material_are_refused(tmp_path, pocket_dict, capsys):
    """analysis.flexible.wall_elements = 1 (exit 2, the field and what is allowed); a clamp on
    the top face over the pocket, whose material the first level removes (exit 2, naming the
    contact's field: the loader refuses it for every workpiece model), before any result is
    written."""
    d = yaml.safe_load(yaml.safe_dump(pocket_dict))
    d["workpiece"]["model"] = "flexible"
    d["analysis"]["criterion"] = "liftoff-restraint"
    d["analysis"]["flexible"] = {"element_size_mm": 50, "patch_half_size_mm": 10, "modes": 12, "wall_elements": 1}
    cfg = tmp_path / "one.yaml"
    cfg.write_text(yaml.safe_dump(d))
    assert main(["stability", str(cfg), "--no-plots", "-o", str(tmp_path / "one.h5")]) == 2
    err = capsys.readouterr().err
    assert "analysis.flexible.wall_elements" in err and "Traceback" not in err, err
    d["analysis"]["flexible"]["wall_elements"] = 2
    d["fixture"]["contacts"].append({"name": "C3", "kind": "clamp", "position_mm": [0, 0, 150], "element": "standard"})
    d["fixture"]["clamp_forces_n"] = [6830, 4330, 2000]
    cfg.write_text(yaml.safe_dump(d))
    out = tmp_path / "top.h5"
    assert main(["stability", str(cfg), "--pass", "2", "--no-plots", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "fixture.contacts[8].position_mm" in err and "removes" in err and "Traceback" not in err, err
    assert not out.exists()


def test_reduction_cached_on_disk_is_the_reduction(flex, setup):
    """The compact form read back from the disk cache (memory cache cleared) equals the one
    built, every array bit for bit; an unreadable cache file is rebuilt (the same frequencies
    on the contact springs) and rewritten, not an error."""
    from clampopt.fe import decision

    pts = setup.tool_position_m
    built = reduced_workpiece(flex, 1, pts)
    key = decision._key(flex, 1, pts)
    path = decision.cache_dir() / f"{key}.npz"
    assert path.is_file()
    decision._CACHE.clear()
    again = reduced_workpiece(flex, 1, pts)
    for name, value in built.to_arrays().items():
        np.testing.assert_array_equal(again.to_arrays()[name], value, err_msg=name)
    path.write_bytes(b"not an npz file")
    decision._CACHE.clear()
    rebuilt = reduced_workpiece(flex, 1, pts)
    k_c = np.full((flex.fixture.n_contacts, 3), 1e8)
    f_built, f_rebuilt = (w.modes(flex.fixture.frames, k_c)[0] for w in (built, rebuilt))
    np.testing.assert_allclose(f_rebuilt, f_built, rtol=1e-9)
    with np.load(path) as arrays:  # rewritten
        assert "mass" in arrays


def test_modal_damping_follows_the_strain_energy(flex, setup):
    """Each mode's damping ratio on the reduced workpiece, the fixture's Rayleigh ratio and the
    material's blended by the mode's strain energy in the part (docs/model.md 4.5), against the
    same blend from the full mesh's modes on the same springs, whose contact share
    flexible_modes computes from the full strain energy (a second method): the six fixture
    modes within 1e-4, the part's two lowest (4.8 kHz, 0.7 of the highest retained mode on
    this coarse mesh: near-degenerate pairs above it mix differently in the two models)
    within 8 %; and the part's modes are damped less than the fixture's."""
    from clampopt.fe.workpiece import flexible_modes
    from clampopt.model.response import modal_damping_ratio

    statics = static_along_pass(setup, FORCES)
    dyn = pass_dynamics(flex, setup, FORCES, statics)
    k_c = dyn.contact_stiffness_n_per_m[0]
    w2, phi = scipy.linalg.eigh(dyn.stiffness_matrix[0], setup.mass_matrix[0])
    zeta_red = modal_damping_ratio(dyn, setup, w2, phi)[:10]
    work = flexible_workpiece(rigid_laws_case(flex), 1)
    full = flexible_modes(work, flex.fixture.frames, k_c, flex.damping, 10)
    share_contacts = full.contact_participation.reshape(10, -1).sum(axis=1)
    zeta_full = share_contacts * flex.damping.ratio(2 * np.pi * full.frequencies_hz) + (1 - share_contacts) * \
        flex.material.damping_ratio
    np.testing.assert_allclose(zeta_red[:6], zeta_full[:6], rtol=1e-4)  # fixture modes: 95 % in the contacts
    np.testing.assert_allclose(zeta_red[6:8], zeta_full[6:8], rtol=0.08)  # the part's first two: 5 % measured
    assert zeta_red.min() < 0.5 * flex.damping.ratio(2 * np.pi * full.frequencies_hz).min()  # part modes: less damped


def test_engaged_point_is_the_arc_centroid_on_the_periphery(flex, setup):
    """Where the force acts, closed forms of the tooth-angle convention (docs/model.md 1.5: phi
    from +y_p towards the feed +x_p): a full slot [0, pi] puts it one radius ahead along the
    feed; the exit quarter [pi/2, pi] of down milling half-way between the feed and -y_p; two
    arcs symmetric about +x_p (a slot split by a thin rib) ahead along the feed as well."""
    from clampopt.model.response import position_frame
    from clampopt.toolpath.source import Engagement

    radius = 0.5 * flex.cutting.diameter_m
    frame = position_frame(flex, setup, 0)  # rows x_p, y_p, z_p
    cases = {((0.0, np.pi),): frame[0],
             ((np.pi / 2, np.pi),): (frame[0] - frame[1]) / np.sqrt(2),
             ((0.2, 1.0), (np.pi - 1.0, np.pi - 0.2)): frame[0]}
    for arcs, direction in cases.items():
        eng = tuple(Engagement(np.array(arcs), 0.005, 1e-4) for _ in range(setup.n_positions))
        pts = engaged_points(flex, dataclasses.replace(setup, engagement=eng))
        np.testing.assert_allclose(pts - setup.tool_position_m, np.tile(radius * direction, (setup.n_positions, 1)),
                                   atol=1e-12)
    assert np.all(setup.workpiece.cut_offsets_m == 0.0)  # the example's points lie on its material
