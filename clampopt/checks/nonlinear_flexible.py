"""The nonlinear arbiter on the flexible workpiece (docs/model.md 7.5, *The flexible
workpiece*): the reduced FE workpiece of :mod:`clampopt.fe.decision` integrated on its
nonlinear contacts by mode acceleration.

The reduced workpiece's own modes reach far above anything the cut excites (81 coordinates
of the thin-wall example: 4.2 kHz to 210 kHz on its contacts), and most of its compliance at
the contacts lies in the high ones (modes up to 64 kHz carry 49 % of it, up to 16 kHz 35 %;
docs/model.md 7.5):
central differences on every coordinate would need steps of 0.15 us, and truncated modes
alone would stiffen every contact by a factor of two or more. So the modes of the
workpiece on its contacts linearised at the static state, ``K Phi = M Phi Lambda`` with
``K = K_w + W diag(k_lin) W^T``, are split at a cut-off:

* the retained modes ``eta`` (at most ``CUTOFF_FACTOR`` times the highest frequency the cut
  excites: the top cutting harmonic or the fastest spindle-tool mode) are integrated by the
  arbiter's central differences, damped by the strain-energy blend of the fast checks
  (:func:`clampopt.model.response.modal_damping_ratio`);
* the modes above respond quasi-statically through the residual flexibility
  ``R = Phi_h Lambda_h^-1 Phi_h^T = K^-1 - Phi_l Lambda_l^-1 Phi_l^T`` (mode acceleration:
  exact in the static limit, with the retained modes' inertia).

The contacts act through their remainder over the linearised law, ``n = x(d) - x0 + k_lin d``,
which vanishes while they behave linearly (:class:`clampopt.kernels.nonlinear.FlexTerms`):
in that regime the arbiter is the linear model of the fast checks, and a separating,
slipping or stiffening contact changes the response through every mode, the quasi-static
ones included.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import scipy.linalg

from clampopt.checks.regeneration import tool_omega_max_rad_per_s
from clampopt.kernels.nonlinear import FlexTerms, NonlinearSystem, RegenSystem
from clampopt.model.case import Case
from clampopt.model.response import PassSetup, modal_damping_ratio
from clampopt.model.statics import StaticSolution

#: retained modes: up to this multiple of the highest frequency the cut excites (its top
#: harmonic, the fastest spindle-tool mode); docs/model.md 7.5 gives the convergence
CUTOFF_FACTOR = 4.0


@dataclass(frozen=True)
class ModalArbiter:
    """The flexible workpiece on its linearised contacts at one position, split at the cut-off."""

    phi: np.ndarray  # (r, n_l) retained modes, mass-normalised
    omega2: np.ndarray  # (n_l,) their squared angular frequencies
    zeta: np.ndarray  # (n_l,) their damping ratios
    residual: np.ndarray  # (r, r) R, the quasi-static modes' flexibility
    wrench: np.ndarray  # (r, 3 n_c) local contact forces -> reduced generalised force
    k_lin_n_per_m: np.ndarray  # (3 n_c,) the contacts' linearised stiffness (local)
    observe: np.ndarray  # (6, r) the rigid-body motion (about the centre of mass), mass-weighted
    cutoff_hz: float
    n_total: int  # the reduced model's coordinates

    @property
    def n_modes(self) -> int:
        return self.phi.shape[1]

    @property
    def omega_max_rad_per_s(self) -> float:
        return float(np.sqrt(max(self.omega2.max(initial=0.0), 0.0)))

    def kernel_terms(self, dt_s: float, damping_model: str, load: np.ndarray, x0: np.ndarray,
                     rg: RegenSystem | None) -> tuple[NonlinearSystem, FlexTerms, RegenSystem | None]:
        """The integrator's system in the retained modes, its :class:`FlexTerms` and the
        regenerative cut in them. ``load`` (n_load, r): the drive table in reduced coordinates;
        ``x0`` (3 n_c,): the contact forces the kernel evaluates at the static state."""
        w = np.sqrt(np.maximum(self.omega2, 0.0))
        c = 2 * self.zeta * w
        a_vel = np.diag((1 - 0.5 * dt_s * c) / (1 + 0.5 * dt_s * c))
        b_vel = np.diag(dt_s / (1 + 0.5 * dt_s * c))
        wr = np.ascontiguousarray(self.phi.T @ self.wrench)  # (n_l, 3 n_c): B^T
        # elastic-motion damping (the rigid arbiter's C K^-1 W diag(k) s', in the modes)
        inel = (c / np.where(self.omega2 > 0, self.omega2, np.inf))[:, None] * wr * self.k_lin_n_per_m
        v_inel_map = np.ascontiguousarray(inel) if damping_model == "elastic" else np.zeros_like(wr)
        rw = self.residual @ self.wrench  # (r, 3 n_c)
        res_cc = np.ascontiguousarray(self.wrench.T @ rw)
        system = NonlinearSystem(a_vel, b_vel, wr, v_inel_map, np.ascontiguousarray(load @ self.phi),
                                 np.zeros(self.n_modes))
        n3 = res_cc.shape[0]
        if rg is not None and rg.active:  # the tool force's and the remainder's quasi-static parts at the cut and the contacts
            res_load, res_cf = np.zeros((1, n3)), rw.T @ rg.force_map
            res_tn, res_tf = rg.wp_cut @ rw, rg.wp_cut @ self.residual @ rg.force_map
            rg = rg._replace(wp_cut=np.ascontiguousarray(rg.wp_cut @ self.phi),
                             force_map=np.ascontiguousarray(self.phi.T @ rg.force_map))
        else:  # the drive table's quasi-static part at the contacts
            res_load, res_cf, res_tn, res_tf = load @ rw, np.zeros((n3, 3)), np.zeros((2, n3)), np.zeros((2, 3))
        contig = np.ascontiguousarray
        flex = FlexTerms(True, self.omega2.copy(), x0.copy(), self.k_lin_n_per_m.copy(), res_cc, contig(res_load),
                         contig(res_cf), contig(res_tn), contig(res_tf), contig(self.observe @ self.phi))
        return system, flex, rg


def excited_hz(case: Case, setup: PassSetup) -> float:
    """The highest frequency the cut excites: its top kept harmonic, or the fastest
    spindle-tool mode (the regenerative chip's vibration)."""
    top = setup.spindle_omega_rad_per_s * float(np.max(setup.harmonic_index)) / (2 * np.pi)
    return max(top, tool_omega_max_rad_per_s(case) / (2 * np.pi))


def modal_arbiter(case: Case, setup: PassSetup, position_index: int, static: StaticSolution,
                  cutoff_hz: float | None = None) -> ModalArbiter:
    """The :class:`ModalArbiter` of a sampled position at the static state ``static``
    (``cutoff_hz``: default ``CUTOFF_FACTOR`` times :func:`excited_hz`; ``inf`` keeps every mode)."""
    p = int(position_index)
    m = setup.mass_matrix[p]
    wr = setup.wrench[p]
    k_lin = np.ascontiguousarray(static.stiffness_n_per_m, float).ravel()
    k = setup.stiffness_matrix + (wr * k_lin) @ wr.T
    w2, phi = scipy.linalg.eigh(k, m)  # mass-normalised: K^-1 = Phi Lambda^-1 Phi^T
    if not w2[0] > 0:
        raise ValueError(f"position {p}: the workpiece on its contacts has a mode at {w2[0]:.3g} rad^2/s^2 "
                         "(not restrained): the arbiter needs every mode held by the contacts")
    cut = CUTOFF_FACTOR * excited_hz(case, setup) if cutoff_hz is None else float(cutoff_hz)
    keep = np.sqrt(w2) / (2 * np.pi) <= cut
    keep[0] = True
    high = phi[:, ~keep]
    residual = (high / w2[~keep]) @ high.T
    dyn = SimpleNamespace(rayleigh_alpha_per_s=case.damping.alpha_per_s, rayleigh_beta_s=case.damping.beta_s,
                          workpiece_damping_ratio=case.material.damping_ratio)
    zeta = modal_damping_ratio(dyn, setup, w2[keep], phi[:, keep])
    rq = setup.rigid_coordinates[p]  # (r, 6)
    mr = rq.T @ m
    observe = np.linalg.solve(mr @ rq, mr)  # (6, r): least squares in the mass metric
    return ModalArbiter(np.ascontiguousarray(phi[:, keep]), w2[keep], zeta, residual, np.ascontiguousarray(wr),
                        k_lin, observe, float(cut), int(len(w2)))
