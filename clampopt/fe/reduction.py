"""Component-mode reduction of the FE workpiece for the decision (docs/model.md Section 4.5).

The contact springs change with every candidate's clamp forces (Hertz stiffness grows with
the preload), so the decision needs the workpiece's dynamics at many contact stiffnesses; a
sparse eigen-solve of the mesh per candidate (4 s at 23 500 DOF) is out of the question. The
springs act only through the contact couplings ``u_c = T u`` (3 translations a contact,
:func:`clampopt.fe.mesh.coupling_matrix`), so the workpiece is reduced once, with those
coordinates kept physical, in the Craig-Bampton form

    u = Psi u_b + Phi_i eta,        T Psi = I,  T Phi_i = 0,

* ``Psi`` (n_dof x 3 n_c): the **constraint modes**, the minimum-strain-energy shapes with one
  contact coordinate at 1 and the others at 0 (Craig & Bampton 1968). With the auxiliary
  springs of :func:`clampopt.fe.mesh.condensed_contact_stiffness`, ``A = K + k_a T^T T``
  (positive definite), ``Psi = A^-1 T^T (T A^-1 T^T)^-1``: the minimiser of ``u^T A u =
  u^T K u + k_a |u_b|^2`` under ``T u = u_b`` is that of ``u^T K u``. The six rigid-body
  motions lie in their span exactly (``K r = 0`` gives ``r = Psi T r``).
* ``Phi_i``: **interior modes**, Rayleigh-Ritz on the span of the lowest ``n_modes`` modes of
  the workpiece on the auxiliary springs (``k_a`` is stiff: close to the fixed-interface
  modes) and of the static responses ``A^-1 T_cut^T`` to unit forces at the given cutting
  points (modal truncation augmentation: Dickens, Nakagawa & Wittbrodt 1997), each with its
  boundary part removed (``x - Psi T x``) and M-orthonormalised (directions below ``tol``
  of the largest dropped).

**Statics are exact** for any contact stiffness ``k``: ``(K + T^T D T) u = f`` with
``f = T^T g`` or ``f = T_cut^T F`` at an enriched cutting point has, by the Woodbury identity,
``u = A^-1 f - A^-1 T^T (...)^-1 T A^-1 f``, inside ``span(A^-1 T^T, A^-1 T_cut^T)`` =
``span(Psi, ...)``; the Galerkin (energy-norm best) solution in a subspace that holds the exact
one is the exact one. The dynamics converge with ``n_modes`` (tests/test_reduction.py,
docs/model.md 4.5). ``K_r = V^T K V`` is block diagonal, ``[S, 0; 0, diag(w_i^2)]`` with ``S``
the condensed (Guyan) stiffness (``K Psi = T^T (G - k_a I)``, ``T Phi_i = 0``); ``M_r = V^T M V``
is full.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from clampopt.fe import mesh as fe
from clampopt.fe.mesh import cutting_coupling
from clampopt.model.response import point_map

#: relative size (of the largest, in the mass norm) below which an enrichment direction is
#: taken as already in the basis
ORTHOGONALITY_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ReducedWorkpiece:
    """The workpiece in Craig-Bampton coordinates ``q = [u_b, eta]`` (module docstring).

    ``u_b`` (first ``3 n_c``): each contact's coupled translation in global components
    (contact ``i`` at ``3i:3i+3``); ``eta``: interior modal coordinates (mass-normalised)."""

    mesh: fe.HexMesh | None  # None in the compact form
    basis: np.ndarray | None  # (n_dof, r) V: u = V q; None in the compact form
    stiffness: np.ndarray  # (r, r) V^T K V, N/m (workpiece only, no contact springs)
    mass: np.ndarray  # (r, r) V^T M V, kg
    n_contacts: int
    interior_frequencies_hz: np.ndarray  # (r - 3 n_c,) of the interior (fixed-interface) modes
    retained_modes: int  # modes of the workpiece on the auxiliary springs in the span
    cut_vectors: int  # directions the cutting-point enrichment added
    highest_retained_hz: float  # frequency of the highest of the retained modes
    contact_points_m: np.ndarray  # (n_c, 3) the coupled centre of each contact's patch (T x)
    density_kg_per_m3: float  # of the mass matrix
    # the decision's compact form (:meth:`compact`): no mesh and basis, the maps at the
    # enriched cutting points kept instead
    mesh_dof: int = 0  # DOF of the mesh reduced
    mesh_volume_error: float = 0.0  # the mesh's volume over the in-process workpiece's, minus 1
    cut_points_m: np.ndarray | None = None  # (n_p, 3)
    cut_maps: np.ndarray | None = None  # (n_p, 3, r) point_map at each
    cut_offsets_m: np.ndarray | None = None  # (n_p,) distance of each outside the mesh (0: inside)

    @property
    def n_boundary(self) -> int:
        return 3 * self.n_contacts

    @property
    def size(self) -> int:
        return self.stiffness.shape[0]

    def compact(self, points_m) -> "ReducedWorkpiece":
        """This reduction without its mesh and basis (``(n_dof, r)``: megabytes), with the
        :meth:`point_map` of ``points_m`` kept: what the decision of a pass needs, small enough
        to cache on disk (``clampopt.fe.decision``)."""
        pts = np.asarray(points_m, float).reshape(-1, 3)
        maps = np.stack([self.point_map(p) for p in pts]) if len(pts) else np.zeros((0, 3, self.size))
        offsets = np.array([cutting_coupling(self.mesh, p)[2] for p in pts])
        return replace(self, mesh=None, basis=None, mesh_dof=self.mesh.n_dof, cut_points_m=pts, cut_maps=maps,
                       cut_offsets_m=offsets)

    def to_arrays(self) -> dict:
        """The compact form as named arrays (``numpy.savez``); :meth:`from_arrays` reads them."""
        if self.basis is not None:
            raise ValueError("to_arrays: the compact form only (ReducedWorkpiece.compact)")
        return {f.name: np.asarray(getattr(self, f.name)) for f in fields(self) if f.name not in ("mesh", "basis")}

    @classmethod
    def from_arrays(cls, arrays) -> "ReducedWorkpiece":
        ints = {"n_contacts", "retained_modes", "cut_vectors", "mesh_dof"}
        floats = {"highest_retained_hz", "density_kg_per_m3", "mesh_volume_error"}
        kw = {}
        for f in fields(cls):
            if f.name in ("mesh", "basis"):
                continue
            v = np.asarray(arrays[f.name])
            kw[f.name] = int(v) if f.name in ints else float(v) if f.name in floats else v
        return cls(mesh=None, basis=None, **kw)

    def contact_springs(self, frames, contact_stiffness_n_per_m) -> np.ndarray:
        """(r, r): ``sum_i R_i^T diag(k_i) R_i`` on each contact's ``u_b`` block."""
        out = np.zeros((self.size, self.size))
        k = np.asarray(contact_stiffness_n_per_m, float)
        for i, r in enumerate(np.asarray(frames, float)):
            b = slice(3 * i, 3 * i + 3)
            out[b, b] = r.T @ np.diag(k[i]) @ r
        return out

    def system_stiffness(self, frames, contact_stiffness_n_per_m) -> np.ndarray:
        """``K_r`` plus the contact springs (the reduced workpiece on its contacts)."""
        return self.stiffness + self.contact_springs(frames, contact_stiffness_n_per_m)

    def modes(self, frames, contact_stiffness_n_per_m, n_modes: int | None = None):
        """Frequencies (Hz) and mass-normalised shapes ``(r, K)`` in reduced coordinates of the
        workpiece on contact springs ``k`` (n_c, 3 local): ``eigh(K_r + K_c, M_r)``."""
        w2, shapes = scipy.linalg.eigh(self.system_stiffness(frames, contact_stiffness_n_per_m), self.mass)
        n = len(w2) if n_modes is None else min(n_modes, len(w2))
        return np.sign(w2[:n]) * np.sqrt(np.abs(w2[:n])) / (2 * np.pi), shapes[:, :n]

    def contact_map(self, frames) -> np.ndarray:
        """(n_c, 3, r): contact ``i``'s local translation ``R_i u_b,i`` per reduced coordinate."""
        out = np.zeros((self.n_contacts, 3, self.size))
        for i, r in enumerate(np.asarray(frames, float)):
            out[i, :, 3 * i:3 * i + 3] = r
        return out

    def point_map(self, point_m) -> np.ndarray:
        """(3, r): the displacement (global) at a point of the mesh per reduced coordinate,
        ``T_cut V`` with the trilinear interpolation of :func:`cutting_coupling`; the
        generalised force of a force ``F`` there is ``point_map.T @ F``. The compact form knows
        the points it kept only."""
        if self.basis is None:
            hit = np.flatnonzero(np.all(np.abs(self.cut_points_m - np.asarray(point_m, float)) <= 1e-12, axis=1))
            if not hit.size:
                raise KeyError(f"point_map: {np.asarray(point_m).tolist()} is not a kept point of the compact form")
            return self.cut_maps[hit[0]]
        nodes, w, _ = cutting_coupling(self.mesh, point_m)
        rows = self.basis[fe.node_dofs(nodes)]  # (8, 3, r)
        return np.einsum("a,ajr->jr", w, rows)

    def expand(self, q) -> np.ndarray:
        """Mesh displacements ``V q`` (n_dof,) or (n_dof, m)."""
        return self.basis @ np.asarray(q, float)

    def rigid_body_coordinates(self, about_m) -> np.ndarray:
        """(r, 6): the reduced coordinates of the six rigid-body motions about ``about_m``
        (translations x, y, z; small rotations about x, y, z): ``u_b = T r``, ``eta = 0``
        (exact: module docstring)."""
        out = np.zeros((self.size, 6))
        out[:self.n_boundary] = point_map(self.contact_points_m - np.asarray(about_m, float)).reshape(-1, 6)
        return out

    def static_compliance(self, frames, gravity_m_per_s2: float) -> tuple[np.ndarray, np.ndarray]:
        """The workpiece's compliance between the contacts in their local frames, ``C`` (3 n_c,
        3 n_c), m/N, and the coupling of the contact forces to its weight, ``c`` (3 n_c,), m:
        its complementary energy under local contact forces ``x`` (on the workpiece) and its
        weight is ``x^T C x / 2 + c^T x`` + const (docs/model.md 3.5).

        The load ``F = T^T g + b`` (contact forces ``g`` global, weight ``b``) is in equilibrium,
        so ``F^T K^+ F / 2`` is the same for every generalised inverse; in Craig-Bampton
        coordinates ``K = diag(S, Lambda)`` exactly, and with ``S^+`` the pseudo-inverse of the
        condensed stiffness ``S`` (null space: the rigid-body motions of the contacts),
        ``C = R S^+ R^T`` and ``c = R S^+ Psi^T b`` (``R``: the contacts' frame rotations)."""
        nb = self.n_boundary
        s = self.stiffness[:nb, :nb]
        rig = self.rigid_body_coordinates(np.zeros(3))
        basis, _ = np.linalg.qr(rig[:nb])  # the contacts' rigid-body motions, orthonormal
        scale = float(np.abs(np.diag(s)).max())
        # S + scale B B^T is regular; on the complement of B its inverse is S^+
        proj = np.eye(nb) - basis @ basis.T
        s_plus = proj @ np.linalg.inv(s + scale * basis @ basis.T) @ proj
        rot = self.contact_map(frames).reshape(nb, -1)[:, :nb]  # block-diagonal frames R
        weight = (self.mass @ rig[:, 2])[:nb] * -float(gravity_m_per_s2)  # Psi^T b
        c_mat = rot @ s_plus @ rot.T
        return 0.5 * (c_mat + c_mat.T), rot @ (s_plus @ weight)

    def with_density(self, density_kg_per_m3: float) -> "ReducedWorkpiece":
        """The same reduction for another density: ``K`` is unchanged and ``M`` scales, so the
        constraint modes, the interior candidates' span and hence the basis are the same; the
        reduced mass scales and the interior frequencies go with ``1/sqrt(density)``."""
        f = float(density_kg_per_m3) / self.density_kg_per_m3
        if f == 1.0:
            return self
        return replace(self, mass=self.mass * f, interior_frequencies_hz=self.interior_frequencies_hz / np.sqrt(f),
                       highest_retained_hz=self.highest_retained_hz / np.sqrt(f),
                       density_kg_per_m3=float(density_kg_per_m3))


def point_coupling(mesh: fe.HexMesh, point_m) -> sp.csr_matrix:
    """``T_cut`` (3, n_dof) of a point (:func:`cutting_coupling`)."""
    nodes, w, _ = cutting_coupling(mesh, point_m)
    return fe.coupling_matrix(mesh.n_dof, nodes, w)


def _mass_orthonormal(x: np.ndarray, m: sp.spmatrix, tol: float, absolute: bool = False) -> np.ndarray:
    """Columns spanning ``x``'s range, M-orthonormal. Directions of the Gram matrix below
    ``tol`` are dropped: relative to its largest (each column first scaled to unit M-norm), or,
    with ``absolute``, as they are (columns already scaled, the part of each left after a
    projection: below ``tol`` it was in the span already)."""
    if x.shape[1] == 0:
        return x
    mx = m @ x
    if not absolute:
        norms = np.sqrt(np.maximum(np.einsum("ij,ij->j", x, mx), 1e-300))
        x, mx = x / norms, mx / norms
    gram = x.T @ mx
    lam, u = np.linalg.eigh(0.5 * (gram + gram.T))
    keep = lam > tol * (1.0 if absolute else max(lam.max(), 1e-300))
    return x @ (u[:, keep] / np.sqrt(lam[keep]))


def reduce_workpiece(work, n_modes: int, cut_points_m=(), tol: float = ORTHOGONALITY_TOL) -> ReducedWorkpiece:
    """Craig-Bampton reduction of a :class:`clampopt.fe.workpiece.FlexibleWorkpiece` with its
    contact couplings as the boundary, ``n_modes`` interior modes and the static responses to
    unit forces at ``cut_points_m`` (m, (k, 3)) as enrichment (module docstring)."""
    mesh, k_mat, m_mat = work.mesh, work.stiffness, work.mass
    t = sp.vstack(list(work.couplings)).tocsr()  # (3 n_c, n_dof), global components
    n_b = t.shape[0]
    k_aux = float(k_mat.diagonal().mean())
    a = (k_mat + k_aux * (t.T @ t)).tocsc()
    try:
        solve = fe._spd_solver(a, mesh.points_m)
    except RuntimeError as err:
        raise ValueError("the contacts do not restrain the workpiece's rigid-body motion") from err
    y = solve(t.T.toarray())  # A^-1 T^T
    h = t @ y
    psi = y @ np.linalg.inv(0.5 * (h + h.T))  # T psi = I
    # interior candidates: modes on the auxiliary springs, static responses at cutting points
    n_modes = int(min(n_modes, work.n_dof - n_b - 1))
    near_fixed = fe.modes(a, m_mat, n_modes, solve=solve)
    cuts = [point_coupling(mesh, p) for p in np.atleast_2d(np.asarray(cut_points_m, float)).reshape(-1, 3)]
    static = solve(sp.vstack(cuts).T.toarray()) if cuts else np.zeros((work.n_dof, 0))
    x = np.hstack([near_fixed.shapes.T, static])
    x = x - psi @ (t @ x)  # boundary part removed: T x = 0
    modal_part = _mass_orthonormal(x[:, :n_modes], m_mat, tol)
    rest = x[:, n_modes:]
    if rest.shape[1]:  # the enrichment's part outside the modes' span, at unit M-norm first
        rest = rest / np.sqrt(np.maximum(np.einsum("ij,ij->j", rest, m_mat @ rest), 1e-300))
        rest = rest - modal_part @ (modal_part.T @ (m_mat @ rest))
        rest = _mass_orthonormal(rest, m_mat, tol, absolute=True)
    x = np.hstack([modal_part, rest])
    kx = x.T @ (k_mat @ x)
    lam, q = scipy.linalg.eigh(0.5 * (kx + kx.T), x.T @ (m_mat @ x))
    phi = x @ q
    v = np.hstack([psi, phi])
    kr = v.T @ (k_mat @ v)
    mr = v.T @ (m_mat @ v)
    centres = (t @ mesh.points_m.reshape(-1)).reshape(-1, 3)  # T x: the patch's weighted centre
    return ReducedWorkpiece(mesh, v, 0.5 * (kr + kr.T), 0.5 * (mr + mr.T), n_b // 3,
                            np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi), n_modes,
                            phi.shape[1] - modal_part.shape[1],
                            float(near_fixed.frequencies_hz[-1]) if n_modes else 0.0, centres,
                            float(work.density_kg_per_m3), mesh_dof=mesh.n_dof,
                            mesh_volume_error=float(getattr(work, "volume_error", 0.0)))
