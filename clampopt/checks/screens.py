"""Fast screens for the nonlinear contact check (docs/model.md Sections 2, 4, 6 and 7).

The fast checks of :mod:`clampopt.checks.stability` judge the LINEAR steady response
(docs/model.md Section 6: ``q_k = H(k Omega) G_k`` with the contact springs linearised at the
static preload, eq. (13)). The arbiter, :mod:`clampopt.checks.nonlinear`, integrates the
Hertz-in-series law with separation (docs/model.md Section 7, check 4). The screens here
are cheap predictions of the arbiter's lift-off verdict (no time integration), validated
against it by ``benchmarks/validate_checks.py`` (table in docs/validation.md).

1. :func:`linear_force_ratio`: lift-off on the linear contact FORCE, ``P_i - k_zi d_zi(t) >= 0``
   (docs/model.md Section 7 check 1 in force form, the linear contact force of Section 6);
   utilisation ``max_t k_zi d_zi / P_i`` (``<= 1`` holds). With the Hertz-in-series law
   ``delta = kappa P^(2/3) + c P`` (eq. (10) in series with the element and workpiece springs)
   ``P / k = (2/3) kappa P^(2/3) + c P`` lies between ``(2/3) delta`` and ``delta``, so this is
   stricter than lift-off on the displacement (eq. (23a), ``d_z <= delta``).
2. :func:`describing_function_ratio`: lift-off on a harmonic-balance estimate of the
   NONLINEAR steady response. Each contact's normal spring is replaced by its
   first-harmonic describing function at the contact's current amplitude ``A`` and mean
   approach ``delta_m`` (Krylov-Bogoliubov equivalent linearisation),

       ``k_eq(delta_m, A) = 1/(pi A) int_0^2pi P(delta_m + A cos th) cos th dth``,
       ``P_m(delta_m, A)  = 1/(2 pi) int_0^2pi P(delta_m + A cos th) dth``,

   with ``P(delta) = 0`` for ``delta <= 0`` (separation). The Hertz law is convex with
   ``P''' < 0``, so ``k_eq < k(delta_m)`` (the contact SOFTENS with amplitude; near a fixture
   resonance the response grows) and ``P_m > P(delta_m)`` (the rectified mean force pushes
   the workpiece off the contact). The oscillating harmonics are solved again with the
   ``k_eq`` springs (damping: Rayleigh on the preload stiffness, as in the arbiter) and the
   mean position by a Newton step on the mean-force balance; the fixed point is iterated
   with under-relaxation. Utilisation ``max_t d_z(t) / delta_m0`` of the converged response
   (``< 1`` holds); a contact whose estimated amplitude reaches its mean approach separates.

No time integration: the linear-force screen costs one static solve and one linear steady
response (about 2.5 ms a pass of 21 positions in the example), the describing-function screen
10-15 fixed-point iterations of batched 6x6 complex solves (15-25 ms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.model.case import Case
from clampopt.model.response import (PassSetup, pass_dynamics, require_rigid_setup, static_along_pass, steady_response,
                                     synthesis_weights)

#: quadrature points over one cycle of the describing-function integrals
N_THETA = 32


@dataclass(frozen=True)
class ScreenResult:
    """Utilisation of a screen at every contact (``<= 1`` holds) and its verdict."""

    ratio: np.ndarray  # (n_c,) max over positions and instants
    ratio_along_pass: np.ndarray  # (n_pos, n_c)
    stable: bool
    iterations: int = 0
    converged: bool = True


def linear_force_ratio(case: Case, setup: PassSetup, clamp_forces_n, statics=None) -> ScreenResult:
    """Lift-off on the linear contact force, ``P_i - k_zi d_zi(t) >= 0`` at every instant
    (docs/model.md Section 7 check 1, force form; Section 6 linear response). Ratio
    ``max_t k_zi d_zi(t) / P_i``; a contact with no static preload has ratio ``inf``."""
    fc = np.asarray(clamp_forces_n, float)
    statics = statics if statics is not None else static_along_pass(setup, fc)
    dyn = pass_dynamics(case, setup, fc, statics)
    resp = steady_response(setup, dyn)
    p = statics.normal_force_n[:, None, :]
    k_d = dyn.contact_stiffness_n_per_m[:, None, :, 2] * resp.contact_displacement_m[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(p > 0, k_d / p, np.inf).max(axis=1)
    ratio = r.max(axis=0)
    return ScreenResult(ratio, r, bool(np.all(ratio <= 1.0)))


def describing_function(laws, mean_approach_m, amplitude_m, n_theta: int = N_THETA):
    """First-harmonic describing function of the Hertz-in-series normal law with separation.

    Returns ``(k_eq, p_mean, k_mean)`` (same shape as the inputs, contacts on the last axis):
    ``k_eq = 1/(pi A) int P(delta_m + A cos th) cos th dth``, the mean force
    ``P_m = 1/(2 pi) int P dth`` and the mean tangent ``1/(2 pi) int P'(delta_m + A cos th) dth``
    (the Jacobian of ``P_m`` in ``delta_m``), by the trapezoidal rule on ``n_theta`` points
    (exact for trigonometric polynomials; the kink at separation converges as ``n^-2``).
    For ``A -> 0``: ``k_eq -> P'(delta_m)``, ``P_m -> P(delta_m)``."""
    dm = np.asarray(mean_approach_m, float)
    a = np.asarray(amplitude_m, float)
    th = 2 * np.pi * np.arange(n_theta) / n_theta
    c = np.cos(th)
    approach = dm[..., None, :] + a[..., None, :] * c[:, None]  # (..., n_theta, n_c)
    p = laws.normal_force_n(approach)
    kz = np.where(p > 0, _normal_stiffness(laws, p), 0.0)
    p_mean = p.mean(axis=-2)
    k_mean = kz.mean(axis=-2)
    first = 2.0 * np.einsum("...tc,t->...c", p, c) / n_theta
    with np.errstate(divide="ignore", invalid="ignore"):
        k_eq = np.where(a > 1e-15, first / a, k_mean)
    return k_eq, p_mean, k_mean


def _normal_stiffness(laws, p):
    """Series normal stiffness dP/d delta at force P (any shape, contacts on the last axis):
    ``1 / ((2/3) kappa P^(-1/3) + c)``, docs/model.md Section 2."""
    return laws.normal_stiffness_n_per_m(np.maximum(p, 1e-300))


def _oscillating(setup: PassSetup, k, c):
    """Harmonics ``q_k = (K - w_k^2 M + i w_k C)^-1 G_k`` (n_pos, n_h, 6), docs/model.md Section 6."""
    omega = setup.spindle_omega_rad_per_s * setup.harmonic_index
    m = setup.mass_matrix[:, None]
    a = k[:, None] - (omega**2)[None, :, None, None] * m + 1j * omega[None, :, None, None] * c[:, None]
    return np.linalg.solve(a, setup.force_harmonics[..., None])[..., 0]


def _contact_normal_time(setup: PassSetup, qh, basis):
    """Normal contact motion d_z(t) (n_pos, n_t, n_c) of harmonics ``qh`` on ``basis``."""
    q = np.matmul(basis, np.concatenate([qh.real, qh.imag], axis=1))
    return np.matmul(q, setup.wrench[:, :, 2::3])  # (n_pos, n_t, n_c)


def _time_basis(setup: PassSetup, exclude_mean: bool):
    omega = setup.spindle_omega_rad_per_s * setup.harmonic_index
    b = np.exp(1j * np.outer(setup.time_s, omega)) * synthesis_weights(setup)
    if exclude_mean:
        b = b * (setup.harmonic_index != 0)
    return np.hstack([b.real, -b.imag])


def describing_function_ratio(case: Case, setup: PassSetup, clamp_forces_n, statics=None,
                              iterations: int = 30, relaxation: float = 0.5, tol: float = 1e-4) -> ScreenResult:
    """Lift-off on the describing-function (harmonic-balance) estimate of the nonlinear
    steady response; see the module docstring. Ratio ``max_t d_z(t) / delta_0`` with
    ``d_z`` the converged mean plus oscillating normal motion and ``delta_0`` the static
    approach (``< 1`` holds). Not converging within ``iterations`` counts as failing."""
    require_rigid_setup(setup, "the describing-function screen")
    fc = np.asarray(clamp_forces_n, float)
    statics = statics if statics is not None else static_along_pass(setup, fc)
    laws = setup.problems[0].laws
    dyn = pass_dynamics(case, setup, fc, statics)
    k_lin = dyn.contact_stiffness_n_per_m  # (n_pos, n_c, 3)
    c = dyn.damping_matrix  # Rayleigh on the preload stiffness, as in the arbiter
    wr = setup.wrench
    wz = wr[:, :, 2::3]  # (n_pos, 6, n_c)
    n_pos = wr.shape[0]
    delta0 = statics.normal_approach_m
    p0 = statics.normal_force_n
    basis = _time_basis(setup, exclude_mean=True)
    i0 = np.flatnonzero(setup.harmonic_index == 0)
    g0 = setup.force_harmonics[:, i0[0]].real if i0.size else np.zeros((n_pos, 6))
    q_mean = np.linalg.solve(dyn.stiffness_matrix, g0[..., None])[..., 0]  # linear mean
    k_z = k_lin[..., 2].copy()
    converged, it = False, 0
    for it in range(1, iterations + 1):
        k_contact = k_lin.copy()
        k_contact[..., 2] = k_z
        kk = np.matmul(wr * k_contact.reshape(n_pos, 1, -1), wr.transpose(0, 2, 1))
        qh = _oscillating(setup, kk, c)
        dz_osc = _contact_normal_time(setup, qh, basis)
        amp = np.abs(dz_osc).max(axis=1)  # (n_pos, n_c)
        d_mean = np.einsum("pic,pi->pc", wz, q_mean)
        dm = delta0 - d_mean
        k_eq, p_mean, k_mean = describing_function(laws, dm, amp)
        # mean balance: W_z (P_m - P_0) - W_t k_t W_t^T q + ... = G_0 - (linear tangential part)
        resid = np.einsum("pic,pc->pi", wz, p_mean - p0) - np.einsum(
            "pij,pj->pi", _tangential_stiffness(wr, k_lin), q_mean) + g0
        k_m = k_lin.copy()
        k_m[..., 2] = np.maximum(k_mean, 1e-3 * k_lin[..., 2])
        jac = np.matmul(wr * k_m.reshape(n_pos, 1, -1), wr.transpose(0, 2, 1))
        q_mean = q_mean + relaxation * np.linalg.solve(jac, resid[..., None])[..., 0]
        k_new = np.maximum(k_eq, 1e-3 * k_lin[..., 2])
        change = np.max(np.abs(k_new - k_z) / k_lin[..., 2])
        k_z = (1 - relaxation) * k_z + relaxation * k_new
        if change < tol and np.max(np.abs(resid)) < tol * max(float(np.max(np.abs(p0))), 1.0):
            converged = True
            break
    d_mean = np.einsum("pic,pi->pc", wz, q_mean)
    dz = d_mean[:, None, :] + dz_osc
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(delta0[:, None] > 0, dz / delta0[:, None], np.inf).max(axis=1)
    ratio = r.max(axis=0)
    stable = bool(converged and np.all(ratio < 1.0))
    return ScreenResult(ratio, r, stable, it, converged)


def _tangential_stiffness(wr, k_lin):
    """Stiffness matrix (n_pos, 6, 6) of the tangential contact springs alone (eq. (13))."""
    n_pos = wr.shape[0]
    k_t = k_lin.copy()
    k_t[..., 2] = 0.0
    return np.matmul(wr * k_t.reshape(n_pos, 1, -1), wr.transpose(0, 2, 1))
