"""Flexible (finite-element) workpiece on its contact springs (docs/model.md Section 4; the
paper's workpiece FEM, Section 2.1.2).

The block is meshed with 8-node hexahedra (``clampopt.mesh``), aligned with the planes of the
material removed before the pass (:mod:`clampopt.model.removal`: the stripe generator's boxes,
a program's Z-map levels), so that deleting the elements more than half inside the removed
region reproduces the removed volume, exactly for boxes. Each contact
spring (Hertz and element in series, linearised at the static preload; no ``k_w``, since the
mesh carries the workpiece's compliance) is attached to the surface nodes of a square patch
through a distributing coupling ``u_c = T_i u``: its stiffness adds
``T_i^T R_i^T diag(k_i) R_i T_i``. The workpiece's local stiffness at a contact (the ``k_w`` of
the rigid model) is the patch stiffness under a unit patch load with the other patches held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from clampopt.fe import FlexibleInputError
from clampopt.fe import mesh as fe
from clampopt.model.case import Case
from clampopt.model.dynamics import Modes


@dataclass(frozen=True)
class FlexibleWorkpiece:
    """Mesh, mesh matrices and contact couplings of the workpiece at one pass."""

    mesh: fe.HexMesh
    stiffness: sp.csr_matrix  # workpiece only (no contact springs), N/m
    mass: sp.csr_matrix  # consistent mass, kg
    couplings: tuple  # (3, n_dof) per contact, u_c = T u (global components)
    element_size_m: float
    patch_half_size_m: float
    density_kg_per_m3: float = float("nan")  # of the mass matrix
    #: the mesh's volume over the exact in-process workpiece's, minus 1 (0 for stripes; a
    #: program's rounded corners and ramps, by elements more than half removed)
    volume_error: float = 0.0

    @property
    def n_dof(self) -> int:
        return self.mesh.n_dof


def mesh_breaks(case: Case, pass_index: int, patch_half_size_m: float | None = None,
                element_size_m: float | None = None) -> tuple:
    """Grid lines through the planes of the material removed before and by pass ``k`` and of
    the finished part (the tool path's ``mesh_planes``: the pocket's and the stripes' faces, a
    program level's floor and footprint), the contact points and the edges of their patches,
    so that the deleted elements reproduce the removed volume (exactly for boxes) and every
    contact patch spans at least 3 x 3 surface nodes (a distributed, not a point, load); with
    ``element_size_m``, also planes that put ``analysis.flexible.wall_elements`` elements
    through each wall and the floor of the finished part thinner than that many elements."""
    breaks = [set(planes) for planes in case.workpiece.tool_path.mesh_planes(pass_index)]
    block = case.workpiece.block
    for p in case.fixture.positions_m:
        for axis in range(3):
            breaks[axis].add(p[axis])
            if patch_half_size_m:
                for v in (p[axis] - patch_half_size_m, p[axis] + patch_half_size_m):
                    if block.lower_m[axis] < v < block.upper_m[axis]:
                        breaks[axis].add(v)
    if element_size_m:  # the finished part's walls and floor: at least wall_elements through them
        n_wall = case.analysis.flexible.wall_elements
        for axis in range(3):
            for a, b in wall_intervals(case, axis):
                if b - a < n_wall * element_size_m:
                    breaks[axis].update(np.linspace(a, b, n_wall + 1)[1:-1].tolist())
    # merge coordinates closer than a nanometre (the same plane computed two ways)
    return tuple(tuple(sorted({round(v, 9) for v in b})) for b in breaks)


def wall_intervals(case: Case, axis: int) -> list[tuple[float, float]]:
    """The finished part's walls (and floor) across ``axis``: the material between a face of
    the block and the parallel face of a slab removed (the pocket; a program level's
    footprint, :meth:`~clampopt.model.removal.RemovedHeightField.slabs`), where the slab does
    not reach the face."""
    block, tp = case.workpiece.block, case.workpiece.tool_path
    out = set()
    for slab in tp.removed_before(tp.n_passes + 1).slabs():
        if slab.lower_m[axis] > block.lower_m[axis] + 1e-9:
            out.add((float(block.lower_m[axis]), float(slab.lower_m[axis])))
        if slab.upper_m[axis] < block.upper_m[axis] - 1e-9:
            out.add((float(slab.upper_m[axis]), float(block.upper_m[axis])))
    return sorted(out)


def flexible_workpiece(case: Case, pass_index: int, element_size_m: float | None = None,
                       patch_half_size_m: float | None = None) -> FlexibleWorkpiece:
    """Build the FE workpiece at the start of pass ``k`` (passes ``1..k-1`` deleted: the
    elements more than half removed, :mod:`clampopt.model.removal`)."""
    an = case.analysis.flexible
    h = element_size_m if element_size_m is not None else an.element_size_m
    half = patch_half_size_m if patch_half_size_m is not None else an.patch_half_size_m
    block = case.workpiece.block
    mesh = fe.box_mesh(block.lower_m, block.upper_m, h, mesh_breaks(case, pass_index, half, h))
    removal = case.workpiece.tool_path.removed_before(pass_index)
    corners = mesh.points_m[mesh.cells]  # (n_el, 8, 3)
    lower, upper = corners.min(axis=1), corners.max(axis=1)
    exact = block.volume_m3 - removal.removed_volume_m3()
    mesh, _ = fe.remove_elements_where(mesh, removal.removed_fraction(lower, upper) > 0.5)
    parts = np.bincount(fe.face_connected_parts(mesh))
    if len(parts) > 1:
        raise FlexibleInputError(
            f"pass {pass_index}: the mesh of the workpiece falls apart into {len(parts)} pieces joined by no element "
            f"face (the largest {parts.max()} of {mesh.n_elements} elements) once the elements more than half cut "
            f"are removed: analysis.flexible.element_size_mm = {h * 1e3:g} is too coarse for the material left "
            "(a wall thinner than half an element, or one that meets the rest along an edge); refine it")
    volume_error = float(mesh.element_volumes_m3().sum() / exact - 1.0)
    mat = case.material
    k = fe.assemble_stiffness(mesh, mat.youngs_modulus_pa, mat.poisson_ratio)
    m = fe.assemble_mass(mesh, mat.density_kg_per_m3)
    couplings = []
    for name, p, n in zip(case.fixture.names, case.fixture.positions_m, case.fixture.normals):
        try:
            nodes, weights = fe.patch_coupling(mesh, p, n, half)
        except ValueError as exc:
            raise FlexibleInputError(
                f"contact {name} at {np.round(p * 1e3, 3).tolist()} mm: no surface of the mesh of pass {pass_index} "
                f"under its patch (analysis.flexible.patch_half_size_mm = {half * 1e3:g}): {exc}") from None
        couplings.append(fe.coupling_matrix(mesh.n_dof, nodes, weights))
    return FlexibleWorkpiece(mesh, k.tocsr(), m.tocsr(), tuple(couplings), h, half, float(mat.density_kg_per_m3),
                             volume_error)


def contact_spring_matrix(work: FlexibleWorkpiece, frames: np.ndarray, contact_stiffness_n_per_m) -> sp.csr_matrix:
    """Sum over contacts of ``T_i^T R_i^T diag(k_i) R_i T_i`` (sparse, n_dof x n_dof)."""
    total = sp.csr_matrix((work.n_dof, work.n_dof))
    for t, r, k in zip(work.couplings, frames, np.asarray(contact_stiffness_n_per_m, float)):
        kg = r.T @ np.diag(k) @ r  # global 3x3
        total = total + t.T @ sp.csr_matrix(kg) @ t
    return total.tocsr()


def local_stiffness(work: FlexibleWorkpiece, frames: np.ndarray) -> np.ndarray:
    """Workpiece local stiffness k_w (n_c, 3) along each contact's local axes: the patch
    translation under a unit patch load, the other patches held rigidly."""
    return fe.workpiece_local_stiffness(work.stiffness, list(work.couplings), frames, points_m=work.mesh.points_m)


def flexible_modes(work: FlexibleWorkpiece, frames: np.ndarray, contact_stiffness_n_per_m, damping,
                   n_modes: int) -> Modes:
    """Lowest modes of the meshed workpiece on its contact springs (sparse shift-invert).

    Contact participation is each contact spring's share of the mode's total strain energy
    (``w^2`` for a mass-normalised mode); the remainder is the workpiece's own strain energy."""
    k_c = contact_spring_matrix(work, frames, contact_stiffness_n_per_m)
    res = fe.modes(work.stiffness + k_c, work.mass, n_modes, points_m=work.mesh.points_m)
    omega = 2 * np.pi * np.maximum(res.frequencies_hz, 0.0)
    shapes = res.shapes  # (K, n_dof)
    k = np.asarray(contact_stiffness_n_per_m, float)
    part = np.empty((shapes.shape[0], len(work.couplings), 3))
    for i, (t, r) in enumerate(zip(work.couplings, frames)):
        d = (r @ (t @ shapes.T)).T  # (K, 3) local contact displacement
        part[:, i, :] = k[i] * d * d
    part /= np.maximum(omega**2, 1e-300)[:, None, None]
    idx = np.argmax(np.abs(shapes), axis=1)
    shapes = shapes * np.sign(shapes[np.arange(len(idx)), idx])[:, None]
    return Modes(res.frequencies_hz, damping.ratio(omega), shapes, part)
