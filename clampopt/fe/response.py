"""Steady-state forced response of the FLEXIBLE (finite-element) workpiece through its lowest
modes (docs/model.md Section 4 and 6; the flexible counterpart of ``simulate.steady_response``).

Model of one pass (built once per set of clamp forces by :func:`flexible_pass_model`):

* the FE workpiece at the pass start (``flexible.flexible_workpiece``: passes ``1..k-1``
  deleted, the current stripe still present), its contact springs linearised at the static
  preloads of the pass start solved with ``k_w = inf`` (as ``modal.flexible_modal``: the mesh
  carries the workpiece compliance), and its lowest ``K`` modes ``Phi`` (Rayleigh damping
  ``C = alpha M + beta (K_mesh + K_c)`` is diagonal in them: ``zeta_r`` from the modes);
* for each sampled tool position a coupling ``u_cut = T_cut u`` of the cutting point (tool
  axis, mid axial depth) to the mesh.  **Choice**: the cutting point is projected onto the
  nearest element (the axis-aligned hexahedron containing it, else the closest one: the
  tool axis can lie just outside the remaining material, e.g. at the radial-depth edge of
  the stripe) and the force is distributed to that element's 8 nodes with the trilinear
  shape-function values at the projected point (weights >= 0, sum 1: the consistent nodal
  load of a point force, and its work conjugate ``u_cut = T_cut u`` is the interpolated
  displacement there).  The modal force is ``Phi T_cut^T F``.

Response (:func:`flexible_steady_response`): the harmonics ``F_h`` of the kinematic cutting
force ``setup.force_n`` at ``setup.harmonic_index`` (rfft / n_t, as the rigid route) give
``eta_rh = (phi_r^T T_cut^T F_h) / (w_r^2 - w_h^2 + 2 i zeta_r w_r w_h)`` and the contact
spring deflections ``d_i = R_i T_i u`` (local frames, index 2 normal, > 0 away from the
element), contact forces ``static - k d``.

**Static correction** (residual flexibility, the "mode-acceleration" form): the full sparse
static problem ``(K_mesh + K_c) u0 = T_cut^T e_j`` is solved once per position for the three
unit force directions (one factorisation for the pass), which gives the exact static
flexibility ``G`` of the contacts (and of the cutting point).  Harmonic 0 (the mean cutting
force) uses ``G F_0`` in place of the truncated modal sum.  With ``static_correction="all"``
(default) every harmonic additionally gets the residual ``(G - sum_r psi_r p_r^T / w_r^2) F_h``
of the modes left out (treated quasi-statically), so that the response is exact in the
static limit and converges fast with the mode count; ``"mean"`` corrects harmonic 0 only,
``"none"`` is the plain modal sum.

Caveats: one mesh (and one set of modes and contact springs) for the whole pass, the one at
its start; the static contact forces along the pass are the rigid-workpiece statics
(``k_w = inf``) solved at the pass start and end and interpolated (``simulate.static_along_pass``).
The contact displacement is the deflection of the contact spring (Hertz + element), not
the rigid model's total approach that also includes ``k_w``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from clampopt.fe import mesh as fe
from clampopt.fe.mesh import cutting_coupling
from clampopt.model.case import Case
from clampopt.model.dynamics import Modes
from clampopt.fe.workpiece import FlexibleWorkpiece, contact_spring_matrix, flexible_modes, flexible_workpiece
from clampopt.model.response import PassSetup, PassStatics, static_along_pass, to_time
from clampopt.model.statics import static_problem

STATIC_CORRECTIONS = ("all", "mean", "none")


@dataclass(frozen=True)
class FlexiblePassModel:
    """FE workpiece of a pass on its contact springs, reduced to ``K`` modes, with the cutting
    point coupling and static flexibilities at every sampled tool position."""

    pass_index: int
    work: FlexibleWorkpiece
    static: PassStatics  # k_w = inf statics at every position (forces used in the response)
    contact_stiffness_n_per_m: np.ndarray  # (n_c, 3) springs of the FE model (pass start)
    modes: Modes  # K modes of the FE workpiece on the springs
    omega_rad_per_s: np.ndarray  # (K,)
    damping_ratio: np.ndarray  # (K,)
    cut_nodes: np.ndarray  # (n_pos, 8) mesh nodes carrying the cutting force
    cut_weights: np.ndarray  # (n_pos, 8) shape-function weights (sum 1)
    cut_offset_m: np.ndarray  # (n_pos,) distance of the cutting point outside the mesh (0: inside)
    cut_modal: np.ndarray  # (n_pos, K, 3) Phi T_cut^T: modal force per unit global force
    contact_modal: np.ndarray  # (n_c, 3, K) R_i T_i Phi^T: local contact displacement per mode
    contact_flexibility: np.ndarray  # (n_pos, n_c, 3, 3) exact static d_i per unit cut force
    cut_flexibility: np.ndarray  # (n_pos, 3, 3) exact static u_cut per unit cut force (global)

    @property
    def n_modes(self) -> int:
        return len(self.omega_rad_per_s)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.modes.frequencies_hz


@dataclass(frozen=True)
class FlexibleSteadyResponse:
    """Periodic steady response of the flexible workpiece over one revolution per position."""

    time_s: np.ndarray  # (n_t,)
    modal_displacement: np.ndarray  # (n_pos, n_t, K) eta (modal part only)
    modal_acceleration: np.ndarray  # (n_pos, n_t, K)
    cut_displacement_m: np.ndarray  # (n_pos, n_t, 3) workpiece at the cutting point, global
    contact_displacement_m: np.ndarray  # (n_pos, n_t, n_c, 3) spring deflection d_i, local
    contact_force_n: np.ndarray  # (n_pos, n_t, n_c, 3) static + dynamic (Q_x, Q_y, P)


def _kw_inf_statics(case: Case, setup: PassSetup, clamp_forces_n) -> PassStatics:
    laws = case.fixture.laws.with_workpiece_stiffness(np.inf)
    fixture = case.fixture.with_laws(laws)
    problems = tuple(static_problem(fixture, m, case.gravity_m_per_s2) for m in setup.masses)
    return static_along_pass(dataclasses.replace(setup, problems=problems), clamp_forces_n)


def flexible_pass_model(case: Case, setup: PassSetup, clamp_forces_n, n_modes: int | None = None,
                        element_size_m: float | None = None, patch_half_size_m: float | None = None,
                        work: FlexibleWorkpiece | None = None) -> FlexiblePassModel:
    """Build the reduced FE model of pass ``setup.pass_index`` for the given clamp forces.

    ``work`` may pass a prebuilt ``flexible_workpiece`` of that pass (it does not depend on
    the clamp forces) to save the mesh assembly when several clamp forces are evaluated."""
    n_modes = n_modes or case.analysis.flexible.modes
    k_pass = setup.pass_index
    statics = _kw_inf_statics(case, setup, clamp_forces_n)
    if work is None:
        work = flexible_workpiece(case, k_pass, element_size_m, patch_half_size_m)
    frames = case.fixture.frames
    k_c = statics.stiffness_n_per_m[0]  # springs at the pass start (the mesh's state)
    modes = flexible_modes(work, frames, k_c, case.damping, n_modes)
    omega = 2 * np.pi * np.maximum(modes.frequencies_hz, 0.0)
    phi = modes.shapes  # (K, n_dof)

    n_pos, n_dof = setup.n_positions, work.n_dof
    nodes = np.empty((n_pos, 8), np.int64)
    weights = np.empty((n_pos, 8))
    offset = np.empty(n_pos)
    for p, pt in enumerate(setup.tool_position_m):
        nodes[p], weights[p], offset[p] = cutting_coupling(work.mesh, pt)
    dofs = fe.node_dofs(nodes.ravel()).reshape(n_pos, 8, 3)
    # Phi T_cut^T: sum_a w_a phi_r[3 n_a + j]
    cut_modal = np.einsum("pa,kpaj->pkj", weights, phi[:, dofs])  # (n_pos, K, 3)

    contact_modal = np.stack([r @ (t @ phi.T) for t, r in zip(work.couplings, frames)])  # (n_c, 3, K)

    # exact static flexibility: one factorisation, 3 right-hand sides per position
    a = work.stiffness + contact_spring_matrix(work, frames, k_c)
    solve = fe._spd_solver(a, work.mesh.points_m)
    rhs = np.zeros((n_dof, n_pos * 3))
    cols = np.arange(n_pos * 3).reshape(n_pos, 3)
    for p in range(n_pos):
        for j in range(3):
            rhs[dofs[p, :, j], cols[p, j]] += weights[p]
    u0 = solve(rhs)  # (n_dof, 3 n_pos)
    t_all = sp.vstack([sp.csr_matrix(r) @ t for t, r in zip(work.couplings, frames)]).tocsr()  # (3 n_c, n_dof)
    n_c = len(work.couplings)
    contact_flex = (t_all @ u0).reshape(n_c, 3, n_pos, 3).transpose(2, 0, 1, 3)
    cut_flex = _cut_flexibility(u0.reshape(n_dof, n_pos, 3), dofs, weights)
    return FlexiblePassModel(k_pass, work, statics, k_c, modes, omega, modes.damping_ratio, nodes, weights,
                             offset, cut_modal, contact_modal, contact_flex, cut_flex)


def _cut_flexibility(u0p: np.ndarray, dofs: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(n_pos, 3, 3): T_cut u0 for the three unit loads of each position."""
    out = np.empty((len(weights), 3, 3))
    for p in range(len(weights)):
        out[p] = np.einsum("a,aij->ij", weights[p], u0p[dofs[p], p, :])
    return out


# ----------------------------------------------------------------------------- response
def modal_receptance(model: FlexiblePassModel, omega_rad_per_s) -> np.ndarray:
    """1 / (w_r^2 - w^2 + 2 i zeta_r w_r w), (n_w, K)."""
    w = np.asarray(omega_rad_per_s, float)[:, None]
    wr, z = model.omega_rad_per_s[None], model.damping_ratio[None]
    return 1.0 / (wr**2 - w**2 + 2j * z * wr * w)


def flexible_harmonics(setup: PassSetup, model: FlexiblePassModel, static_correction: str = "all"):
    """Harmonics (complex, rfft / n_t) of eta (n_pos, n_h, K), contact deflections
    (n_pos, n_h, n_c, 3) and cutting-point displacement (n_pos, n_h, 3)."""
    if static_correction not in STATIC_CORRECTIONS:
        raise ValueError(f"static_correction must be one of {STATIC_CORRECTIONS}")
    idx = np.asarray(setup.harmonic_index)
    omega = setup.spindle_omega_rad_per_s * idx
    f_h = (np.fft.rfft(setup.force_n, axis=0) / len(setup.time_s))[idx]  # (n_h, 3)
    fm = np.einsum("pkj,hj->phk", model.cut_modal, f_h)  # modal forces (n_pos, n_h, K)
    eta = fm * modal_receptance(model, omega)[None]
    d = np.einsum("icr,phr->phic", model.contact_modal, eta)
    u = np.einsum("pkj,phk->phj", model.cut_modal, eta)
    if static_correction != "none":
        inv_w2 = 1.0 / model.omega_rad_per_s**2
        d_modal_static = np.einsum("icr,r,prj->picj", model.contact_modal, inv_w2, model.cut_modal)
        u_modal_static = np.einsum("pri,r,prj->pij", model.cut_modal, inv_w2, model.cut_modal)
        res_d = model.contact_flexibility - d_modal_static  # (n_pos, n_c, 3, 3)
        res_u = model.cut_flexibility - u_modal_static
        rows = np.arange(len(idx)) if static_correction == "all" else np.flatnonzero(idx == 0)
        d[:, rows] += np.einsum("picj,hj->phic", res_d, f_h[rows])
        u[:, rows] += np.einsum("pij,hj->phi", res_u, f_h[rows])
    return eta, d, u


def flexible_steady_response(setup: PassSetup, model: FlexiblePassModel,
                             static_correction: str = "all") -> FlexibleSteadyResponse:
    """Steady periodic response of the flexible workpiece by modal superposition (with the
    static correction, see the module docstring)."""
    eta_h, d_h, u_h = flexible_harmonics(setup, model, static_correction)
    omega = setup.spindle_omega_rad_per_s * np.asarray(setup.harmonic_index)
    n_pos, n_h = d_h.shape[:2]
    n_c = d_h.shape[2]
    eta = to_time(setup, eta_h)
    acc = to_time(setup, -(omega**2)[None, :, None] * eta_h)
    d = to_time(setup, d_h.reshape(n_pos, n_h, -1)).reshape(n_pos, -1, n_c, 3)
    u = to_time(setup, u_h)
    forces = model.static.forces[:, None] - model.contact_stiffness_n_per_m[None, None] * d
    return FlexibleSteadyResponse(setup.time_s, eta, acc, u, d, forces)
