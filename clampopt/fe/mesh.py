"""Hexahedral finite-element model of the workpiece (SI units: m, kg, Pa, N).

8-node trilinear hexahedra in VTK node order, 3 DOF per node, node-major DOF
numbering ``dof = 3*node + component``, 2x2x2 Gauss quadrature, isotropic
linear elasticity.  By default the element carries the 9 Wilson-Taylor
incompatible (bubble) modes ``1 - xi_k**2`` per element, condensed statically,
with Taylor's centre-Jacobian correction so that the patch test is passed
(Taylor, Beresford & Wilson 1976; Abaqus C3D8I).  Fully integrated trilinear
hexes shear-lock in bending; see ``tests/test_mesh.py`` for the comparison.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import ceil

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from clampopt.model.dynamics import Modes

# Reference corners in VTK order; the 2x2x2 Gauss points (unit weights) are corners/sqrt(3).
_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
_GAUSS = _CORNERS / np.sqrt(3.0)
# Element faces as node cycles whose right-hand normal points out of the element.
_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4],
                   [2, 3, 7, 6], [0, 4, 7, 3], [1, 2, 6, 5]])
_CHUNK = 2048  # elements per vectorised batch (bounds temporary memory)


def _shape(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trilinear N_a = prod_k (1 + xi_k c_ak)/8 and dN_a/dxi_k at points xi (g,3)."""
    t = 1.0 + xi[:, None, :] * _CORNERS[None]                      # (g,8,3)
    dn = np.stack([_CORNERS[:, k] * np.prod(np.delete(t, k, axis=2), axis=2)
                   for k in range(3)], axis=2) / 8.0
    return t.prod(axis=2) / 8.0, dn


_N_G, _DN_G = _shape(_GAUSS)            # (8 gauss, 8 nodes), (8, 8, 3)
_DN_0 = _shape(np.zeros((1, 3)))[1][0]  # (8, 3) at the element centre
# Bubble modes P_m = 1 - xi_m^2: dP_m/dxi_k = -2 xi_m delta_mk at each Gauss point, (g, m, k).
_DP_G = -2.0 * _GAUSS[:, :, None] * np.eye(3)[None]


@dataclass(frozen=True, eq=False)
class HexMesh:
    """Unstructured 8-node hexahedral mesh: nodes ``points_m`` (n,3), ``cells`` (n_el,8)."""

    points_m: np.ndarray
    cells: np.ndarray

    def __post_init__(self) -> None:
        pts = np.ascontiguousarray(self.points_m, dtype=float)
        cells = np.ascontiguousarray(self.cells, dtype=np.int64)
        if pts.ndim != 2 or pts.shape[1] != 3 or cells.ndim != 2 or cells.shape[1] != 8:
            raise ValueError("points_m must be (n_nodes, 3) and cells (n_elements, 8)")
        if cells.size and (cells.min() < 0 or cells.max() >= len(pts)):
            raise ValueError("cells reference nodes outside points_m")
        object.__setattr__(self, "points_m", pts)
        object.__setattr__(self, "cells", cells)

    @property
    def n_nodes(self) -> int:
        return len(self.points_m)

    @property
    def n_elements(self) -> int:
        return len(self.cells)

    @property
    def n_dof(self) -> int:
        return 3 * self.n_nodes

    def element_centroids_m(self) -> np.ndarray:
        """Mean of the 8 element nodes, (n_el, 3)."""
        return self.points_m[self.cells].mean(axis=1)

    def element_volumes_m3(self) -> np.ndarray:
        """V_e = sum_g det J(xi_g) (2x2x2 Gauss, exact for trilinear geometry), (n_el,)."""
        return _jacobian_dets(self.points_m[self.cells]).sum(axis=1)


def node_dofs(nodes) -> np.ndarray:
    """Global DOFs (n,3) of the given nodes: ``3*node + component``."""
    return 3 * np.asarray(nodes, dtype=np.int64)[:, None] + np.arange(3)


def grid_mesh(x_m, y_m, z_m) -> HexMesh:
    """Tensor-product hex mesh on strictly increasing grid lines along x, y, z."""
    axes = [np.asarray(a, dtype=float) for a in (x_m, y_m, z_m)]
    if any(len(a) < 2 or np.any(np.diff(a) <= 0) for a in axes):
        raise ValueError("each axis needs >= 2 strictly increasing grid coordinates")
    shape = tuple(len(a) for a in axes)
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    idx = np.arange(points.shape[0]).reshape(shape)
    nx, ny, nz = (s - 1 for s in shape)
    offs = ((_CORNERS + 1) / 2).astype(int)
    cells = np.stack([idx[i:i + nx, j:j + ny, k:k + nz].ravel() for i, j, k in offs], axis=1)
    return HexMesh(points, cells)


def _grid_lines(lo: float, hi: float, element_size_m: float, breaks) -> np.ndarray:
    """Box ends + interior breaks; each interval split into ceil(length/size) equal elements."""
    tol = 1e-9 * (hi - lo)
    knots = [lo]
    for b in sorted(float(b) for b in breaks if lo + tol < b < hi - tol):
        if b - knots[-1] > tol:
            knots.append(b)
    knots.append(hi)
    lines = [np.array([lo])]
    for a, b in zip(knots[:-1], knots[1:]):
        n = max(1, ceil((b - a) / element_size_m - 1e-9))
        lines.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(lines)


def box_mesh(lower_m, upper_m, element_size_m: float, breaks_m=((), (), ())) -> HexMesh:
    """Structured mesh of the box [lower, upper] with grid lines through ``breaks_m[axis]``."""
    lo, hi = np.asarray(lower_m, dtype=float), np.asarray(upper_m, dtype=float)
    if np.any(hi <= lo) or element_size_m <= 0:
        raise ValueError("need upper_m > lower_m on every axis and element_size_m > 0")
    return grid_mesh(*(_grid_lines(lo[a], hi[a], element_size_m, breaks_m[a]) for a in range(3)))


def remove_elements(mesh: HexMesh, boxes_m) -> tuple[HexMesh, np.ndarray]:
    """Delete elements whose centroid is inside any box (lower(3), upper(3)); renumber nodes.

    Returns the new mesh and ``old_to_new`` (n_nodes_old,), -1 for dropped nodes.
    """
    c = mesh.element_centroids_m()
    drop = np.zeros(mesh.n_elements, dtype=bool)
    for lower, upper in boxes_m:
        drop |= np.all((c >= np.asarray(lower)) & (c <= np.asarray(upper)), axis=1)
    return remove_elements_where(mesh, drop)


def remove_elements_where(mesh: HexMesh, drop) -> tuple[HexMesh, np.ndarray]:
    """Delete the elements where ``drop`` (n_elements,) is true; renumber nodes (see
    :func:`remove_elements`)."""
    cells = mesh.cells[~np.asarray(drop, bool)]
    used = np.zeros(mesh.n_nodes, dtype=bool)
    used[cells] = True
    old_to_new = np.full(mesh.n_nodes, -1, dtype=np.int64)
    old_to_new[used] = np.arange(used.sum())
    return HexMesh(mesh.points_m[used], old_to_new[cells]), old_to_new


# ----------------------------------------------------------------------------- elements
def _jacobian_dets(x: np.ndarray) -> np.ndarray:
    """det J at the Gauss points, J_ij = dx_j/dxi_i = sum_a dN_a/dxi_i x_aj; (e,8)."""
    return np.linalg.det(np.einsum("gai,eaj->egij", _DN_G, x))


def _gradients(x: np.ndarray, incompatible_modes: bool) -> tuple[np.ndarray, np.ndarray]:
    """Physical shape-function gradients dN/dx = J^-1 dN/dxi, (e,g,8[+3],3), and det J (e,g).

    Bubble gradients use Taylor's correction dP/dx = (det J0 / det J) J0^-1 dP/dxi, whose
    Gauss integral vanishes, so constant strain is represented exactly (patch test).
    """
    jac = np.einsum("gai,eaj->egij", _DN_G, x)
    det = np.linalg.det(jac)
    if np.any(det <= 0):
        raise ValueError("inverted or degenerate element (det J <= 0 at a Gauss point)")
    grads = np.einsum("egij,gaj->egai", np.linalg.inv(jac), _DN_G)
    if incompatible_modes:
        jac0 = np.einsum("ai,eaj->eij", _DN_0, x)
        bub = np.einsum("eij,gmj->egmi", np.linalg.inv(jac0), _DP_G)
        bub *= (np.linalg.det(jac0)[:, None] / det)[:, :, None, None]
        grads = np.concatenate([grads, bub], axis=2)
    return grads, det


def _element_stiffness(x: np.ndarray, lam: float, mu: float,
                       incompatible_modes: bool) -> np.ndarray:
    """K_(ai)(bj) = int lam N_a,i N_b,j + mu (N_a,j N_b,i + delta_ij N_a,k N_b,k) dV, (e,24,24).

    Bubble DOFs alpha are condensed: K = K_uu - K_ua K_aa^-1 K_au.
    """
    grads, det = _gradients(x, incompatible_modes)
    e, g, n, _ = grads.shape
    gf = grads.reshape(e, g, 3 * n)
    a = np.matmul((gf * det[:, :, None]).transpose(0, 2, 1), gf).reshape(e, n, 3, n, 3)
    h = np.einsum("eakbk->eab", a)
    k = lam * a + mu * a.swapaxes(2, 4) + mu * h[:, :, None, :, None] * np.eye(3)[:, None, :]
    k = k.reshape(e, 3 * n, 3 * n)
    if incompatible_modes:
        k_ua = k[:, :24, 24:]
        k = k[:, :24, :24] - k_ua @ np.linalg.solve(k[:, 24:, 24:], k_ua.transpose(0, 2, 1))
    return 0.5 * (k + k.transpose(0, 2, 1))


def _assemble(cells: np.ndarray, blocks: np.ndarray, dof_per_node: int, n: int) -> sp.csr_matrix:
    """Sum element matrices (e,m,m) into an n x n CSR matrix (COO with duplicates -> CSR)."""
    dofs = (dof_per_node * cells[:, :, None] + np.arange(dof_per_node)).reshape(len(cells), -1)
    m = dofs.shape[1]
    rows = np.repeat(dofs, m, axis=1).ravel()
    cols = np.tile(dofs, (1, m)).ravel()
    return sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def lame_parameters(youngs_modulus_pa: float, poisson_ratio: float) -> tuple[float, float]:
    """lambda = E nu/((1+nu)(1-2nu)), mu = E/(2(1+nu))  [Pa]."""
    e, nu = youngs_modulus_pa, poisson_ratio
    return e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))


def assemble_stiffness(mesh: HexMesh, youngs_modulus_pa: float, poisson_ratio: float,
                       incompatible_modes: bool = True) -> sp.csr_matrix:
    """Global stiffness K (n_dof x n_dof) [N/m], symmetric."""
    lam, mu = lame_parameters(youngs_modulus_pa, poisson_ratio)
    x = mesh.points_m[mesh.cells]
    ke = np.concatenate([_element_stiffness(x[s:s + _CHUNK], lam, mu, incompatible_modes)
                         for s in range(0, mesh.n_elements, _CHUNK)])
    return _assemble(mesh.cells, ke, 3, mesh.n_dof)


def assemble_mass(mesh: HexMesh, density_kg_per_m3: float) -> sp.csr_matrix:
    """Consistent mass M_(ai)(bj) = delta_ij rho int N_a N_b dV  [kg]."""
    det = _jacobian_dets(mesh.points_m[mesh.cells])
    me = density_kg_per_m3 * np.einsum("eg,ga,gb->eab", det, _N_G, _N_G)
    scalar = _assemble(mesh.cells, me, 1, mesh.n_nodes)
    return sp.kron(scalar, sp.identity(3), format="csr")


def _nested_dissection(graph: sp.csr_matrix, points_m: np.ndarray, leaf: int = 32) -> np.ndarray:
    """Geometric nested-dissection node order: bisect at the median of the longest extent;
    the upper-half nodes adjacent to the lower half form the separator, numbered last."""
    n = graph.shape[0]

    def split(nodes: np.ndarray) -> list[np.ndarray]:
        if nodes.size <= leaf:
            return [nodes]
        c = points_m[nodes]
        axis = int(np.argmax(np.ptp(c, axis=0)))
        low = c[:, axis] < np.median(c[:, axis])
        if low.all() or not low.any():
            return [nodes]
        mask = np.zeros(n)
        mask[nodes[low]] = 1.0
        sep = ~low & ((graph @ mask)[nodes] > 0)
        return split(nodes[low]) + split(nodes[~low & ~sep]) + [nodes[sep]]

    return np.concatenate(split(np.arange(n)))


def _spd_solver(a: sp.spmatrix, points_m=None):
    """Factorise a symmetric positive definite matrix once; returns ``b -> a^-1 b``.

    With node coordinates (a = 3 DOF per node) the DOFs are ordered by geometric nested
    dissection and factorised without pivoting (2-3x less fill and time than SuperLU's
    default COLAMD on 3-D meshes); otherwise SuperLU defaults are used.
    """
    a = sp.csc_matrix(a)
    if points_m is None:
        return spla.splu(a).solve
    points_m = np.asarray(points_m, dtype=float)
    if a.shape[0] != 3 * len(points_m):
        raise ValueError("points_m must hold one node per 3 matrix rows")
    coo = a.tocoo()
    graph = sp.csr_matrix((np.ones(coo.nnz), (coo.row // 3, coo.col // 3)),
                          shape=(len(points_m),) * 2)
    perm = node_dofs(_nested_dissection(graph, points_m)).ravel()
    lu = spla.splu(sp.csc_matrix(a[perm][:, perm]), permc_spec="NATURAL",
                   diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    inverse = np.argsort(perm)
    return lambda b: lu.solve(b[perm])[inverse]


# ----------------------------------------------------------------------------- modes
def modes(k_mat: sp.spmatrix, m_mat: sp.spmatrix, n_modes: int, shift_hz: float = 1.0,
          points_m=None, tol: float = 1e-10, solve=None) -> Modes:
    """Lowest ``n_modes`` of K phi = w^2 M phi by shift-invert Lanczos (ARPACK eigsh).

    The shift sigma = -(2 pi shift_hz)^2 is negative, so K - sigma M is positive definite
    even for a free-free body (six zero modes); it is factorised once (pass the mesh's
    ``points_m`` for the faster nested-dissection ordering).  ``tol``: ARPACK Ritz tolerance;
    4 extra guard modes are computed and dropped. Returns :class:`clampopt.model.dynamics.Modes`
    (shapes as rows, ``(n_modes, n_dof)``; no damping or participation yet). ``solve``: a
    factorisation of ``k_mat`` itself (positive definite; ``b -> k_mat^-1 b``), used with
    sigma = 0 in place of a new one.
    """
    sigma = 0.0 if solve is not None else -(2.0 * np.pi * shift_hz) ** 2
    solve = solve or _spd_solver(k_mat - sigma * m_mat, points_m)
    op_inv = spla.LinearOperator(k_mat.shape, matvec=solve, dtype=float)
    n_guard = min(n_modes + 4, k_mat.shape[0] - 1)  # guard vectors help catch repeated roots
    v0 = np.random.default_rng(0).uniform(-1.0, 1.0, k_mat.shape[0])  # ARPACK's start: seeded (reproducible)
    w2, phi = spla.eigsh(k_mat, k=n_guard, M=m_mat, sigma=sigma, which="LM", OPinv=op_inv,
                         tol=tol, v0=v0)
    # Rayleigh-Ritz on the Lanczos basis: exact K- and M-orthogonality of the returned shapes.
    w2, q = scipy.linalg.eigh(phi.T @ (k_mat @ phi), phi.T @ (m_mat @ phi))
    w2, phi = w2[:n_modes], phi @ q[:, :n_modes]
    return Modes(np.sign(w2) * np.sqrt(np.abs(w2)) / (2.0 * np.pi), None, np.ascontiguousarray(phi.T), None)


# ----------------------------------------------------------------------------- contacts
def boundary_faces(mesh: HexMesh) -> np.ndarray:
    """Element faces used by exactly one element, (n_f,4) node cycles with outward normal."""
    faces = mesh.cells[:, _FACES].reshape(-1, 4)
    _, inverse, counts = np.unique(np.sort(faces, axis=1), axis=0,
                                   return_inverse=True, return_counts=True)
    return faces[counts[inverse.ravel()] == 1]


def face_connected_parts(mesh: HexMesh) -> np.ndarray:
    """(n_elements,) the label of the piece each element belongs to, pieces being joined
    through shared faces (two elements that touch along an edge or at a corner only are not
    joined: such a joint has no stiffness of its own)."""
    from scipy.sparse.csgraph import connected_components

    faces = np.sort(mesh.cells[:, _FACES].reshape(-1, 4), axis=1)
    owner = np.repeat(np.arange(mesh.n_elements), len(_FACES))
    _, inverse = np.unique(faces, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(inverse, kind="stable")
    shared = np.nonzero(np.diff(inverse[order]) == 0)[0]  # consecutive equal faces: two elements
    a, b = owner[order[shared]], owner[order[shared + 1]]
    graph = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(mesh.n_elements, mesh.n_elements))
    return connected_components(graph, directed=False)[1]


def _plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane unit axes: t1 = global axis least aligned with n (projected), t2 = n x t1."""
    t1 = np.eye(3)[np.argmin(np.abs(normal))]
    t1 = t1 - (t1 @ normal) * normal
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(normal, t1)


_QX, _QW = np.polynomial.legendre.leggauss(8)
_QS, _QT = (a.ravel() for a in np.meshgrid(_QX, _QX, indexing="ij"))
_QUAD_W = np.outer(_QW, _QW).ravel()
_QC = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
_QN = (1 + _QS[:, None] * _QC[:, 0]) * (1 + _QT[:, None] * _QC[:, 1]) / 4  # (64, 4)
_QDN = np.stack([_QC[:, 0] * (1 + _QT[:, None] * _QC[:, 1]),
                 _QC[:, 1] * (1 + _QS[:, None] * _QC[:, 0])], axis=2) / 4  # (64, 4, 2)


def patch_coupling(mesh: HexMesh, point_m, normal, half_size_m: float,
                   tol_m: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of a distributing coupling (RBE3-like) for a square contact patch.

    ``normal`` points INTO the workpiece; the patch lies on boundary faces with outward normal
    -normal through ``point_m`` (plane distance <= tol_m, default 1e-3 x mean element size),
    with |(x - p).t1|, |(x - p).t2| <= half_size_m (t1, t2 from the global axes, see
    ``_plane_axes``).  Weight of node a = int_{faces & patch} N_a dA (8x8 Gauss per face quad,
    exact when the patch edges follow grid lines -> trapezoidal weights), normalised to sum 1.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    p = np.asarray(point_m, dtype=float)
    if tol_m is None:
        tol_m = 1e-3 * float(np.cbrt(mesh.element_volumes_m3().mean()))
    faces = boundary_faces(mesh)
    xf = mesh.points_m[faces]                                              # (f,4,3)
    fn = np.cross(xf[:, 2] - xf[:, 0], xf[:, 3] - xf[:, 1])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    keep = (fn @ -n > 1 - 1e-6) & np.all(np.abs((xf - p) @ n) <= tol_m, axis=1)
    faces, xf = faces[keep], xf[keep]
    t1, t2 = _plane_axes(n)

    def in_patch(x):
        r = x - p
        return (np.abs(r @ t1) <= half_size_m + tol_m) & (np.abs(r @ t2) <= half_size_m + tol_m)

    xq = np.einsum("qa,fai->fqi", _QN, xf)
    dx = np.einsum("qak,fai->fqki", _QDN, xf)
    da = np.linalg.norm(np.cross(dx[:, :, 0], dx[:, :, 1]), axis=2) * _QUAD_W * in_patch(xq)
    area = np.bincount(faces.ravel(), np.einsum("fq,qa->fa", da, _QN).ravel(),
                       minlength=mesh.n_nodes)
    nodes = np.unique(faces)
    nodes = nodes[in_patch(mesh.points_m[nodes]) & (area[nodes] > 0)]
    if nodes.size == 0:
        raise ValueError(f"patch_coupling: no boundary node with inward normal {n.tolist()} "
                         f"within {half_size_m} m of {p.tolist()} (plane tol {tol_m} m); "
                         "enlarge the patch, refine the mesh or add grid breaks there")
    return nodes, area[nodes] / area[nodes].sum()


def coupling_matrix(n_dof: int, node_indices, weights) -> sp.csr_matrix:
    """T (3, n_dof): u_c = T u = sum_a w_a u_a; a contact force f is distributed as T^T f."""
    nodes = np.asarray(node_indices, dtype=np.int64)
    w = np.asarray(weights, dtype=float)
    rows = np.repeat(np.arange(3), nodes.size)
    cols = (3 * nodes[None, :] + np.arange(3)[:, None]).ravel()
    return sp.csr_matrix((np.tile(w, 3), (rows, cols)), shape=(3, n_dof))


def condensed_contact_stiffness(k_mat: sp.spmatrix, couplings, points_m=None) -> np.ndarray:
    """Stiffness S (3n_c x 3n_c) of the workpiece seen by the patch translations u_c = C u.

    S u_c = f for forces C^T f, i.e. S = C K^+ C^T inverted on the contacts.  Computed with
    ONE factorisation of A = K + k C^T C (auxiliary springs k = mean diag K on every patch):
    C A^-1 C^T = (S + k I)^-1, hence S = (C A^-1 C^T)^-1 - k I exactly.  The patches together
    must restrain the rigid-body motion (>= 3 non-collinear patches), else A is singular.
    """
    c = sp.vstack(couplings).tocsr()
    k_aux = float(k_mat.diagonal().mean())
    try:
        solve = _spd_solver(k_mat + k_aux * (c.T @ c), points_m)
    except RuntimeError as err:
        raise ValueError("contacts do not restrain the rigid-body motion") from err
    h = c @ solve(c.T.toarray())
    s = np.linalg.inv(0.5 * (h + h.T)) - k_aux * np.eye(c.shape[0])
    return 0.5 * (s + s.T)


def _flexibility(a: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """a^-1 of a symmetric PSD matrix with eigenvalues clipped at rtol*max (mechanisms -> ~0)."""
    lam, v = np.linalg.eigh(a)
    return (v / np.maximum(lam, rtol * max(lam.max(), 0.0) + 1e-300)) @ v.T


def workpiece_local_stiffness(k_mat: sp.spmatrix, couplings, frames,
                              penalty_n_per_m: float | None = None, points_m=None) -> np.ndarray:
    """Stiffness 1/(e^T T_i u) [N/m] at contact i along each frame row e, shape (n_c, 3).

    u solves K u = T_i^T e with the other patches held: rigidly (u_c,j = 0 exactly, i.e.
    Lagrange multipliers; penalty_n_per_m=None) or on springs of penalty_n_per_m per
    direction.  Uses ``condensed_contact_stiffness`` (one factorisation for all contacts;
    ``points_m`` selects the nested-dissection ordering).  Where the held patches leave a
    mechanism (e.g. fewer than 3 non-collinear other patches) the stiffness is ~0.
    """
    s = condensed_contact_stiffness(k_mat, couplings, points_m)
    frames = np.asarray(frames, dtype=float)
    frames = frames / np.linalg.norm(frames, axis=2, keepdims=True)
    n_c = len(couplings)
    out = np.empty((n_c, 3))
    for i in range(n_c):
        blk = slice(3 * i, 3 * i + 3)
        if penalty_n_per_m is None:
            flex = _flexibility(s[blk, blk])
        else:
            springs = np.full(3 * n_c, float(penalty_n_per_m))
            springs[blk] = 0.0
            flex = _flexibility(s + np.diag(springs))[blk, blk]
        out[i] = 1.0 / np.einsum("ki,ij,kj->k", frames[i], flex, frames[i])
    return out


def cutting_coupling(mesh: HexMesh, point_m) -> tuple[np.ndarray, np.ndarray, float]:
    """Nodes (8,), trilinear weights (8,) and outside distance of a point on the mesh.

    The point is projected on the nearest (axis-aligned) element: the one containing it,
    else the closest; the weights are the shape functions at the projected point."""
    p = np.asarray(point_m, float)
    x = mesh.points_m[mesh.cells]  # (n_el, 8, 3)
    lo, hi = x.min(axis=1), x.max(axis=1)
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    dist = np.linalg.norm(gap, axis=1)
    # among equally near elements (point on a shared face/edge) any will do: the
    # interpolation is continuous across elements
    e = int(np.argmin(dist))
    xi = np.clip(2.0 * (p - lo[e]) / (hi[e] - lo[e]) - 1.0, -1.0, 1.0)
    corner = np.sign(x[e] - 0.5 * (lo[e] + hi[e]))  # (8, 3) +-1 of each node
    w = np.prod(1.0 + corner * xi, axis=1) / 8.0
    return mesh.cells[e].copy(), w, float(dist[e])
