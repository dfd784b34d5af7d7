"""Material removal on the FE mesh (clampopt.model.removal, docs/model.md 4.5): a program's
Z-map partitions its removed volume exactly over the elements, its levels are floors (not
ramps), a program that cuts what the stripe generator cuts gives the stripe generator's
mesh and modes, the walls of a program's pocket are the pocket's, and a contact on material
the program removes is refused."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from clampopt.cli import main
from clampopt.io.config import load_config, modified
from clampopt.model.geometry import Box
from clampopt.model.removal import LEVEL_AREA_SHARE, RemovedHeightField

from .conftest import COARSE_FLEXIBLE, POCKET

TOP_M = 0.004


def field(heights_m) -> RemovedHeightField:
    """A Z-map of 1 mm cells over a block from the origin, 4 mm high."""
    h = np.asarray(heights_m, float)
    block = Box(np.zeros(3), np.array([h.shape[0] * 1e-3, h.shape[1] * 1e-3, TOP_M]))
    return RemovedHeightField(block, h, np.array([0.0, 0.0, 1e-3, 1e-3, 0.0]))


def element_grid(xs, ys, zs):
    """Lower and upper corners (n, 3) of the boxes of a grid through the given lines."""
    lo, hi = [], []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        for y0, y1 in zip(ys[:-1], ys[1:]):
            for z0, z1 in zip(zs[:-1], zs[1:]):
                lo.append((x0, y0, z0))
                hi.append((x1, y1, z1))
    return np.array(lo), np.array(hi)


def test_a_height_field_partitions_its_removed_volume_over_any_cell_aligned_grid():
    """Conservation: for elements whose XY edges are cell edges, the removed shares times the
    element volumes sum to the Z-map's removed volume, at any z planes; closed forms for one
    element: a column cut to half its height is half removed."""
    rng = np.random.default_rng(7)
    f = field(rng.uniform(0.0, TOP_M, (8, 6)))
    for _ in range(5):
        xs = np.unique(np.concatenate([[0, 8], rng.choice(np.arange(1, 8), 3, replace=False)])) * 1e-3
        ys = np.unique(np.concatenate([[0, 6], rng.choice(np.arange(1, 6), 2, replace=False)])) * 1e-3
        zs = np.unique(np.concatenate([[0.0, 0.004], rng.uniform(0.0, 0.004, 3)]))
        lo, hi = element_grid(xs, ys, zs)
        share = f.removed_fraction(lo, hi)
        assert np.all((share >= 0) & (share <= 1))
        assert np.sum(share * np.prod(hi - lo, axis=1)) == pytest.approx(f.removed_volume_m3(), rel=1e-12)
    half = field(np.full((8, 6), 0.002))
    lo, hi = element_grid(np.array([0, 0.002]), np.array([0, 0.003]), np.array([0, 0.004]))
    assert half.removed_fraction(lo, hi) == pytest.approx([0.5])
    lo, hi = element_grid(np.array([0, 0.002]), np.array([0, 0.003]), np.array([0, 0.002, 0.004]))
    assert half.removed_fraction(lo, hi) == pytest.approx([0.0, 1.0])


def test_levels_are_the_floors_a_program_leaves_not_its_ramps():
    """A floor at 2 mm over 20 x 20 cells and, beside it, a ramp whose every height covers one
    cell (0.23 % of the removed cells, under LEVEL_AREA_SHARE): one level, the floor, its slab
    the floor's footprint from 2 mm to the top."""
    h = np.full((40, 30), TOP_M)
    h[10:30, 5:25] = 0.002
    h[35, :] = np.linspace(0.0039, 0.0031, 30)
    assert 1 / 430 < LEVEL_AREA_SHARE
    f = field(h)
    np.testing.assert_allclose(f.levels_m(), [0.002])
    (slab,) = f.slabs()
    np.testing.assert_allclose(slab.lower_m, [0.010, 0.005, 0.002], atol=1e-15)
    np.testing.assert_allclose(slab.upper_m, [0.030, 0.025, TOP_M], atol=1e-15)
    for planes, expected in zip(f.planes(), ([0.010, 0.030], [0.005, 0.025], [0.002, TOP_M])):
        np.testing.assert_allclose(sorted(planes), expected, atol=1e-15)


@pytest.fixture(scope="module")
def flexible_shoulder(shoulder):
    """The open-shoulder example and its exported program on the coarse flexible mesh."""
    stripes, gcode, _ = shoulder
    return modified(stripes, COARSE_FLEXIBLE), modified(gcode, COARSE_FLEXIBLE)


def test_a_program_that_cuts_the_stripes_meshes_as_the_stripe_generator(flexible_shoulder):
    """Two sources of the same cut must give the same FE workpiece: before the first pass the
    same mesh; at pass 20 (level 2, stripe 4) the program's mesh has other grid lines (a
    level's footprint, not each stripe's edges) but the same volume, and its lowest ten
    modes on 2e8 N/m contact springs agree within 1e-3 (measured 4.5e-4)."""
    from clampopt.fe.decision import rigid_laws_case
    from clampopt.fe.workpiece import flexible_modes, flexible_workpiece

    stripes, gcode = (rigid_laws_case(c) for c in flexible_shoulder)
    first = [flexible_workpiece(c, 1) for c in (stripes, gcode)]
    np.testing.assert_array_equal(first[0].mesh.cells, first[1].mesh.cells)
    np.testing.assert_allclose(first[0].mesh.points_m, first[1].mesh.points_m, atol=1e-12)
    a, b = (flexible_workpiece(c, 20) for c in (stripes, gcode))
    assert a.mesh.n_elements != b.mesh.n_elements
    assert b.mesh.element_volumes_m3().sum() == pytest.approx(a.mesh.element_volumes_m3().sum(), rel=1e-12)
    assert abs(b.volume_error) < 1e-12

    class Damping:
        @staticmethod
        def ratio(omega):
            return np.full_like(omega, 0.01)

    fx = stripes.fixture
    springs = np.full((fx.n_contacts, 3), 2e8)
    fa, fb = (flexible_modes(w, fx.frames, springs, Damping, 10).frequencies_hz for w in (a, b))
    np.testing.assert_allclose(fb, fa, rtol=1e-3)


def test_a_programs_pocket_has_the_stripe_pockets_walls():
    """configs/pocket-gcode.yaml clears configs/pocket.yaml's pocket by offset contours: the
    walls its finished part leaves (the wall_elements check's intervals) are the pocket's."""
    from clampopt.fe.workpiece import wall_intervals

    stripes, program = load_config(POCKET), load_config(POCKET.with_name("pocket-gcode.yaml"))
    for axis in range(3):
        walls = wall_intervals(stripes, axis)
        assert walls and np.allclose(wall_intervals(program, axis), walls, rtol=0, atol=1e-9)


def test_a_contact_on_material_the_program_removes_is_refused(shoulder, tmp_path, capsys):
    """A clamp on the top face over the open shoulder: the program takes the face away from
    under it (the stripe generator's pocket is refused the same way at validation)."""
    _, _, root = shoulder
    d = yaml.safe_load((root / "gcode.yaml").read_text())
    d["gcode"]["program"] = str(root / "stripes.nc")
    d["fixture"]["contacts"][6]["position_mm"] = [0, 100, 150]
    (tmp_path / "top.yaml").write_text(yaml.safe_dump(d))
    assert main(["stability", str(tmp_path / "top.yaml"), "--pass", "1"]) == 2
    err = capsys.readouterr().err
    assert "fixture.contacts[6].position_mm" in err and "material the program removes" in err
    assert "z = 0.00 mm" in err and "Traceback" not in err


def test_a_mesh_that_falls_apart_is_refused():
    """Elements joined along an edge only are two pieces (no shared face): between them the mesh
    has no stiffness of its own, which is why flexible_workpiece refuses a mesh the removal
    leaves in pieces (exit 2, naming analysis.flexible.element_size_mm)."""
    from clampopt.fe import mesh as fe

    mesh = fe.box_mesh(np.zeros(3), np.array([2.0, 2.0, 1.0]), 1.0)  # 2 x 2 x 1 elements
    c = mesh.element_centroids_m()
    diagonal, _ = fe.remove_elements_where(mesh, (c[:, 0] < 1) != (c[:, 1] < 1))  # two corner elements left
    assert len(np.unique(fe.face_connected_parts(diagonal))) == 2
    assert len(np.unique(fe.face_connected_parts(mesh))) == 1
