"""Nonlinear time-domain check, "the arbiter" (docs/model.md Section 7, check 4).

The rigid workpiece (6 DOF ``q = (u, theta)`` about the centre of mass at one sampled tool
position, docs/model.md Section 1 and 4) is integrated in time on NONLINEAR contacts, starting from the
static clamping state (docs/model.md Section 3) and driven by the kinematic cutting force of that
position. The flexible workpiece (a flexible set-up, :mod:`clampopt.checks.nonlinear_flexible`) is
integrated the same way in its retained modes, the modes above them quasi-static (docs/model.md
7.5, *The flexible workpiece*). The check holds when no contact separates after the entry transient and the
workpiece's mean position stops drifting.

Model (the choices the specification leaves open are marked *)
-----------------------------------------------------

* **Normal law.** Contact ``i`` pushes with ``P_i = P(delta_i - d_zi)``, the inverse of the
  Hertz-in-series law ``delta = kappa P^(2/3) + c_n P`` of docs/model.md Section 2
  (:meth:`ContactLaws.normal_force_n`), ``delta_i`` its static approach and ``d_zi`` the
  local normal motion of the workpiece (``> 0`` away from the element). ``P = 0`` when the
  approach is lost (separation); re-contact is automatic.
* **Clamps*.** ``clamp_model="locked"`` (default): the clamp is force-controlled while the
  workpiece is clamped, which sets its preload ``F_c`` (eq. (18), the static state), and the
  actuator does not move during the cut: its tip is a fixed support behind the same
  Hertz-element-workpiece chain as a locator, so ``P_c = P(delta_c - d_zc)``. This is the
  clamp of the linear dynamics the arbiter verifies (docs/model.md Section 4 puts the clamp's contact
  spring into ``K``), and it is what a real actuator does at the fixture's frequencies
  (200-600 Hz): a screw or toggle clamp is mechanically locked, and the pressure supply of
  a hydraulic clamp cannot move oil at the tooth frequency (its oil column adds further
  series stiffness, not included). ``clamp_model="force"``: the ideal force-controlled
  limit (an actuator infinitely compliant at every frequency, e.g. a pneumatic clamp
  with a large reservoir): ``P_c = F_c`` at all times, the tip follows the workpiece
  (it cannot separate) and the clamp adds no normal stiffness. Either way the clamp's
  tangential spring and friction act as at a locator.
* **Tangential law*.** Elastic springs of stiffness ``k_tj(P) = 1/(c0 P^(-1/3) + c1_j)``
  (Mindlin at the CURRENT normal force in series with the element and the workpiece,
  docs/model.md Section 2) with Coulomb stick/slip by a return mapping on the friction cone each step.
  Default ``tangential_model="elastic"``: ``Q = Q_ref - k_t(P) u`` with ``u`` (local) the
  elastic tangential displacement since the reference state, which is the static state
  (``Q_ref = Q_static``, ``u = 0`` at the start) or, after a separation, the unloaded
  contact (``Q_ref = 0``). Each step ``Q_trial = Q_ref - k_t(P_n+1) (u_n + d_t,n+1 -
  d_t,n)``; if ``|Q_trial| > mu P``, ``Q = mu P Q_trial/|Q_trial|`` (radial return, exact
  for the isotropic tangential springs of the configurations), the difference
  ``(Q - Q_trial)/k_t`` is slip, accumulated per contact, and ``u = (Q_ref - Q)/k_t``.
  This is docs/model.md Section 7 check 2's ``Q(t) = Q - k_t d_t(t)`` with the stiffness following the
  normal force and with slip. It is elastic in the strict sense: while a contact sticks
  its force is a function of the current configuration, so a sticking workpiece cannot
  drift, and it linearises exactly to the linear model. Alternatives, for comparison:
  ``"incremental"``, the rate form ``Q_n+1 = Q_n - k_t(P) dd_t``: with ``k_t`` following
  ``P`` it is hypo-elastic, the work of a closed cycle of ``(P, d_t)`` does not vanish,
  and it ratchets with no slip at all (measured on the example with friction unlimited:
  1.6e-5 m/rev at the paper's forces, 160 times the drift tolerance; with friction,
  5.6e-7 m/rev at forces where the elastic law settles to no drift), an artefact that
  would decide the verdict, so it is not the default. ``"secant"``,
  ``Q = -k_t(P) e`` with ``e`` the deformation from the unloaded contact: elastic too,
  but it adds the first-order coupling ``(dk_t/dP) e dP`` that the linear model lacks (2-3
  % of the dynamic contact forces at small amplitude in the example). ``"preload"``:
  ``k_t`` fixed at the static preload. A separated contact carries no force.
* **Start.** ``q = 0, q' = 0`` with the static forces ``(P_i, Q_i)`` of
  :func:`clampopt.model.statics.solve_static`. Gravity is represented by minus the contact
  wrench evaluated by this module's own force routine at ``q = 0``, so the discrete system
  is in equilibrium there exactly; the difference to the true weight (the static solver's
  and the Hertz inversion's round-off, ~1e-9 N) is reported as ``initial_residual_n``.
* **Damping*.** Rayleigh ``C = alpha M + beta K_lin`` (``K_lin`` the contact stiffness
  linearised at the static preload, docs/model.md Section 4) acting on the ELASTIC part of the motion
  (``damping_model="elastic"``, default): ``F_d = -C v_el`` with
  ``v_el = v - K_lin^-1 W diag(k_lin) s'``, ``s'`` the local inelastic rates (slip; the
  whole local motion of a separated contact; the normal motion of a ``force`` clamp).
  While every contact sticks, ``v_el = v`` and the damping is exactly the linear
  model's; a workpiece sliding rigidly on its contacts is not damped, as no contact
  deforms (plain ``C v``, ``damping_model="absolute"``, holds gross slip back by a
  viscous drag ``alpha m v`` that no part of the fixture provides, and so hides part
  of the drift this check looks for). The inelastic rate is extrapolated from the last
  two steps to the step's midpoint (second order; the sliding-block test meets the
  Coulomb acceleration to 1e-8).
* **Drive.** The kinematic cutting generalised force of the position,
  ``setup.generalized_force[p]``, periodic over the revolution and linearly interpolated
  between its samples (a force jump is smeared over one sample, 1/256 revolution in the
  example, well above every fixture mode's frequency), scaled by ``load_scale`` and
  ramped up linearly over ``ramp_revolutions`` (default 1) so that the start is not an
  impact. ``constant_load`` (6,) replaces it by a constant generalised force (tests).
* **Integrator*.** Central differences with half-step velocities (explicit for the contact
  forces, the linear damping averaged over the step):
  ``(M + dt/2 C) v_n+1/2 = (M - dt/2 C) v_n-1/2 + dt (F(q_n) + C v_inel)``,
  ``q_n+1 = q_n + dt v_n+1/2``. Second-order, conditionally stable for ``dt < 2/omega``;
  the default step is ``dt <= dt_factor * 2/omega_max`` (``dt_factor = 0.1``) with
  ``omega_max`` the highest mode of the linearised system (Hertz stiffening by a factor 2
  in force raises it by 12 %), rounded down to a whole number of steps per force sample.
  The loop is compiled with numba (:mod:`clampopt.kernels.nonlinear`, cached on disk):
  one position of the example over 20 revolutions (10 240 steps) takes ~0.03 s, a whole
  pass of 21 positions ~0.6 s.
  ``check_convergence=True`` repeats the run at ``dt/2``.

Outputs per run: :class:`NonlinearResult` (histories decimated to the setup's sampling).
Drift: the workpiece's mean position over each revolution, its change per revolution
averaged over the last ``drift_window`` revolutions; ``contact_drift_per_rev_m`` is that
drift at every contact point (translation and rotation together), and the verdict uses
the largest of it and the centre of mass's. ``stable`` = no separation after the
transient (``min P <= 0`` at some contact, or a contact-loss event) and drift per
revolution below ``drift_tol_m``. A contact that is lifted off in the static state
already counts as separated.

Limits: small rotations and displacements (contact points and moment arms stay where
they are: gross slip is detected, not followed far; a drifting result is reliable as a
verdict, its positions after millimetres of drift are not), the flexible workpiece's modes
above the cut-off quasi-static, a reference-state elastic tangential spring rather than the
full Mindlin-Deresiewicz load-history dependence, no actuator stiffness or force-control
bandwidth for the clamps.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import scipy.linalg

from clampopt.kernels.nonlinear import (CONE_TOLERANCE, TANGENTIAL_ELASTIC, TANGENTIAL_INCREMENTAL,  # noqa: F401
                                       TANGENTIAL_PRELOAD, TANGENTIAL_SECANT, ContactOutput, ContactParams,
                                       NonlinearStepping, NonlinearSystem, TangentialState, contact_forces,
                                       integrate_contact_nonlinear)
from clampopt.checks.regeneration import DEFECT_FLOOR, regen_system, regeneration_summary, tool_omega_max_rad_per_s
from clampopt.checks.nonlinear_flexible import modal_arbiter
from clampopt.checks.nonlinear_result import NonlinearPassResult, NonlinearResult  # noqa: F401 (re-exported)
from clampopt.model.case import Case
from clampopt.model.response import PassSetup
from clampopt.model.statics import StaticSolution, solve_static

CLAMP_MODELS = ("locked", "force")
#: tangential spring laws: "elastic" Q = Q_ref - k_t(P) u (u: elastic tangential displacement
#: from the reference state, the static state or, after a separation, the unloaded contact);
#: "incremental" Q_n+1 = Q_n - k_t(P) dd (hypo-elastic rate form); "secant" Q = -k_t(P) e
#: (e: elastic deformation from the unloaded contact); "preload" as "elastic" with k_t at
#: the static preload
TANGENTIAL_MODELS = ("elastic", "incremental", "secant", "preload")
#: the kernel's tangential mode index of each law
_TANGENTIAL_MODE = {"elastic": TANGENTIAL_ELASTIC, "incremental": TANGENTIAL_INCREMENTAL,
                    "secant": TANGENTIAL_SECANT, "preload": TANGENTIAL_PRELOAD}
DAMPING_MODELS = ("elastic", "absolute")



# --------------------------------------------------------------------------- driver


def linear_matrices(setup: PassSetup, position_index: int, static: StaticSolution, damping):
    """M, K_lin, C = alpha M + beta K_lin and the contact stiffness (n_c, 3) at the preload."""
    m = setup.mass_matrix[position_index]
    w = setup.wrench[position_index]
    k_c = static.stiffness_n_per_m
    k = (w * k_c.ravel()) @ w.T
    c = damping.alpha_per_s * m + damping.beta_s * k
    return m, k, c, k_c


def _steps_per_revolution(steps_per_tooth_or_dt, n_samples: int, flutes: int, rev_s: float, dt_max: float) -> int:
    if steps_per_tooth_or_dt is None:
        sub = max(1, math.ceil((rev_s / n_samples) / dt_max))
        return n_samples * sub
    if isinstance(steps_per_tooth_or_dt, (int, np.integer)):
        if steps_per_tooth_or_dt < 1:
            raise ValueError("steps_per_tooth_or_dt: steps per tooth must be >= 1")
        return int(steps_per_tooth_or_dt) * flutes
    dt = float(steps_per_tooth_or_dt)
    if not dt > 0:
        raise ValueError("steps_per_tooth_or_dt: a time step must be positive")
    return max(1, math.ceil(rev_s / dt * (1 - 1e-12)))


def _load_table(setup: PassSetup, position_index: int, steps_per_rev: int) -> np.ndarray:
    """The periodic cutting generalised force at the step times, linearly interpolated."""
    g = setup.generalized_force[position_index]  # (n_t, 6)
    n_t = g.shape[0]
    s = np.arange(steps_per_rev) * (n_t / steps_per_rev)
    i0 = np.floor(s).astype(int) % n_t
    i1 = (i0 + 1) % n_t
    w = (s - np.floor(s))[:, None]
    return np.ascontiguousarray((1 - w) * g[i0] + w * g[i1])


def _check_options(setup: PassSetup, position_index: int, clamp_model: str, tangential_model: str,
                   damping_model: str) -> tuple[int, int]:
    """Validate the model names and the position; return (position index, tangential mode)."""
    if clamp_model not in CLAMP_MODELS:
        raise ValueError(f"clamp_model {clamp_model!r}: use one of {CLAMP_MODELS}")
    if tangential_model not in TANGENTIAL_MODELS:
        raise ValueError(f"tangential_model {tangential_model!r}: use one of {TANGENTIAL_MODELS}")
    mode = _TANGENTIAL_MODE[tangential_model]
    if damping_model not in DAMPING_MODELS:
        raise ValueError(f"damping_model {damping_model!r}: use one of {DAMPING_MODELS}")
    p_idx = int(position_index)
    if not 0 <= p_idx < setup.n_positions:
        raise ValueError(f"position_index {position_index}: the setup has positions 0..{setup.n_positions - 1}")
    return p_idx, mode


def _revolution_windows(case: Case, revolutions, ramp_revolutions: float, transient_revolutions: int | None,
                        drift_window: int | None) -> tuple[int, int, int]:
    """Revolutions, transient revolutions and drift window (in revolutions), defaulted and checked."""
    n_rev = int(revolutions if revolutions is not None else case.analysis.revolutions)
    if n_rev < 3:
        raise ValueError("revolutions: at least 3 (a transient and two revolutions to measure drift)")
    if transient_revolutions is None:
        transient_revolutions = min(math.ceil(ramp_revolutions) + 4, n_rev - 2)
    transient_revolutions = int(max(0, transient_revolutions))
    if transient_revolutions > n_rev - 2:
        raise ValueError("transient_revolutions must leave at least two revolutions")
    if drift_window is None:
        drift_window = min(5, n_rev - transient_revolutions - 1)
    drift_window = int(drift_window)
    if not 1 <= drift_window <= n_rev - 1:
        raise ValueError("drift_window must be between 1 and revolutions - 1")
    return n_rev, transient_revolutions, drift_window


def _omega_max_rad_per_s(m: np.ndarray, k: np.ndarray) -> float:
    """Highest natural angular frequency of the linearised system (M, K_lin)."""
    w2 = scipy.linalg.eigh(k, m, eigvals_only=True)
    return float(np.sqrt(max(w2.max(), 0.0)))


def _time_step_s(case: Case, setup: PassSetup, omega_max_rad_per_s: float, steps_per_tooth_or_dt,
                 dt_factor: float, steps_per_revolution: int | None, per_tooth: bool = False) -> tuple[int, float]:
    """Steps per revolution and time step (s), checked against the central-difference limit;
    ``per_tooth``: a whole number of steps a tooth period (the regenerative chip's delay)."""
    omega_max = omega_max_rad_per_s
    rev_s = 2 * np.pi / setup.spindle_omega_rad_per_s
    n_samples = setup.generalized_force.shape[1]
    if steps_per_revolution is not None:
        spr = int(steps_per_revolution)
    else:
        spr = _steps_per_revolution(steps_per_tooth_or_dt, n_samples, case.cutting.flutes, rev_s,
                                    dt_factor * 2.0 / omega_max)
    if per_tooth and spr % case.cutting.flutes:
        spr += case.cutting.flutes - spr % case.cutting.flutes
    dt = rev_s / spr
    if dt * omega_max >= 1.8:
        raise ValueError(f"time step {dt:.3g} s is too large for the highest contact mode "
                         f"({omega_max / (2 * np.pi):.4g} Hz): central differences need dt < 2/omega")
    return spr, dt


def _velocity_update(m: np.ndarray, k: np.ndarray, c: np.ndarray, k_c: np.ndarray, wr: np.ndarray,
                     dt_s: float, damping_model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half-step velocity matrices a_vel, b_vel and the elastic-motion damping map v_inel_map."""
    # elastic-motion damping map: v_inel = K^-1 W diag(k) s', C v_inel added to the force
    try:
        kinv_wk = np.linalg.solve(k, wr * k_c.ravel())
    except np.linalg.LinAlgError:
        kinv_wk = np.linalg.pinv(k) @ (wr * k_c.ravel())
    v_inel_map = np.ascontiguousarray(c @ kinv_wk) if damping_model == "elastic" else np.zeros_like(wr)
    lhs = m + 0.5 * dt_s * c
    a_vel = np.linalg.solve(lhs, m - 0.5 * dt_s * c)
    b_vel = dt_s * np.linalg.inv(lhs)
    return a_vel, b_vel, v_inel_map


def _contact_params(case: Case, laws, static: StaticSolution, k_c: np.ndarray, clamp_forces_n: np.ndarray,
                    mode: int, clamp_model: str) -> ContactParams:
    """Per-contact constants of the nonlinear laws at the static state (force-controlled clamps marked)."""
    fx = case.fixture
    n_c = fx.n_contacts
    force_clamp = np.zeros(n_c, np.bool_)
    clamp_force = np.zeros(n_c)
    clamp_force[fx.n_locators:] = clamp_forces_n
    if clamp_model == "force":
        force_clamp[fx.n_locators:] = True
    delta = laws.normal_approach_m(static.normal_force_n)
    kappa = np.ascontiguousarray(laws.normal_power_compliance, float)
    lin = np.ascontiguousarray(laws.normal_linear_compliance_m_per_n, float)
    c0 = np.ascontiguousarray(laws.tangential_power_compliance, float)
    c1 = np.ascontiguousarray(laws.tangential_linear_compliance_m_per_n, float)
    mu = np.ascontiguousarray(laws.friction_coefficient, float)
    k_pre = np.ascontiguousarray(k_c[:, :2], float)
    return ContactParams(mode, k_pre, delta, kappa, lin, c0, c1, mu, force_clamp, clamp_force)


def _initial_tangential_state(static: StaticSolution, k_pre_n_per_m: np.ndarray,
                              tangential_model: str) -> TangentialState:
    """Tangential state (q_ref, u_t, q_t) of the static state for the tangential model."""
    q_static = np.ascontiguousarray(static.tangential_force_n, float).copy()
    if tangential_model == "secant":
        # reference: the unloaded contact, deformed by the static tangential force
        q_ref0 = np.zeros_like(q_static)
        with np.errstate(divide="ignore", invalid="ignore"):
            u_t0 = np.ascontiguousarray(np.where(k_pre_n_per_m > 0, -q_static / k_pre_n_per_m, 0.0))
    else:
        q_ref0 = q_static
        u_t0 = np.zeros_like(q_static)
    return TangentialState(q_ref0, u_t0, q_static)


def _static_forces(cp: ContactParams, state0: TangentialState) -> tuple[np.ndarray, np.ndarray]:
    """Local contact forces (3 n_c,) and normal forces (n_c,) at q = 0, as the kernel evaluates them."""
    n_c = cp.delta.shape[0]
    out0 = ContactOutput(np.zeros(3 * n_c), np.zeros(3 * n_c), np.zeros(n_c), np.zeros(n_c))
    contact_forces(np.zeros(3 * n_c), np.zeros(3 * n_c), cp,
                   TangentialState(state0.q_ref.copy(), state0.u_t.copy(), state0.q_t.copy()), out0)
    return out0.x, out0.p


def _static_balance(cp: ContactParams, state0: TangentialState, wr: np.ndarray,
                    gravity_wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normal forces (N) at q = 0, the constant force (N) replacing the weight, and the residual (N)."""
    # forces at q = 0 as this module evaluates them: they replace the weight exactly
    x0, p0 = _static_forces(cp, state0)
    contact_wrench0 = wr @ x0
    initial_residual = contact_wrench0 + gravity_wrench
    const_force = -contact_wrench0
    return p0, const_force, initial_residual


def _drive_table(setup: PassSetup, position_index: int, steps_per_rev: int, load_scale: float,
                 constant_load) -> np.ndarray:
    """The scaled periodic drive table (N, N m), one row a step, or a one-row constant load."""
    if constant_load is not None:
        # a constant load is ramped like the cutting force: a one-row periodic table (a wrench
        # about the centre of mass; on the flexible workpiece its rigid-body generalised force)
        load = np.asarray(constant_load, float).reshape(1, 6) * load_scale
        return load if setup.rigid_coordinates is None else load @ setup.rigid_coordinates[position_index].T
    return _load_table(setup, position_index, steps_per_rev) * load_scale


def _build_result(case: Case, setup: PassSetup, p_idx: int, clamp_forces_n: np.ndarray, static: StaticSolution,
                  histories, *, clamp_model: str, tangential_model: str, damping_model: str, dt_s: float,
                  steps_per_rev: int, revolutions: int, ramp_revolutions: float, transient_revolutions: int,
                  drift_window: int, omega_max_rad_per_s: float, decimate: int, drift_tol_m: float,
                  initial_residual_n: np.ndarray, regeneration=None) -> NonlinearResult:
    """:class:`NonlinearResult` from the integrator's histories and per-revolution statistics."""
    fx = case.fixture
    hist_q, hist_x, min_p, max_p, slip_rev, sep_rev, mean_q = histories[:7]
    after = slice(transient_revolutions, revolutions)
    n_after = revolutions - transient_revolutions
    window = min(drift_window, len(mean_q) - 1)
    dq = (mean_q[-1] - mean_q[-1 - window]) / max(window, 1)
    arms = _contact_arms_m(case, setup, p_idx)
    contact_drift = np.linalg.norm(dq[:3] + np.cross(dq[3:], arms), axis=1)
    return NonlinearResult(
        names=fx.names,
        position_index=p_idx,
        clamp_forces_n=clamp_forces_n,
        clamp_model=clamp_model,
        tangential_model=tangential_model,
        damping_model=damping_model,
        dt_s=dt_s,
        steps_per_revolution=steps_per_rev,
        revolutions=revolutions,
        ramp_revolutions=float(ramp_revolutions),
        transient_revolutions=transient_revolutions,
        drift_window=drift_window,
        omega_max_rad_per_s=omega_max_rad_per_s,
        time_s=np.arange(hist_q.shape[0]) * decimate * dt_s,
        displacement=hist_q,
        normal_force_n=hist_x[:, :, 2].copy(),
        tangential_force_n=hist_x[:, :, :2].copy(),
        static_normal_force_n=static.normal_force_n.copy(),
        static_tangential_force_n=static.tangential_force_n.copy(),
        min_normal_force_per_rev_n=min_p,
        max_normal_force_per_rev_n=max_p,
        slip_per_revolution_history_m=slip_rev,
        separation_events_per_rev=sep_rev,
        mean_position=mean_q,
        min_normal_force_n=min_p[after].min(axis=0),
        max_normal_force_n=max_p[after].max(axis=0),
        slip_per_rev_m=slip_rev[after].sum(axis=0) / n_after,
        separation_events=sep_rev[after].sum(axis=0),
        separation_events_total=sep_rev.sum(axis=0),
        drift_per_rev_m=dq[:3].copy(),
        drift_rotation_per_rev_rad=dq[3:].copy(),
        contact_drift_per_rev_m=contact_drift,
        drift_tol_m=float(drift_tol_m),
        initial_residual_n=initial_residual_n,
        regeneration=regeneration,
    )


def _with_half_step_convergence(result: NonlinearResult, case: Case, setup: PassSetup, static: StaticSolution,
                                load_scale: float, constant_load) -> NonlinearResult:
    """``result`` with ``convergence`` filled by a repeat of the run at half the time step."""
    fine = simulate_nonlinear(case, setup, result.position_index, result.clamp_forces_n, result.revolutions,
                              None, result.drift_tol_m, load_scale, constant_load,
                              clamp_model=result.clamp_model, tangential_model=result.tangential_model,
                              damping_model=result.damping_model,
                              ramp_revolutions=result.ramp_revolutions,
                              transient_revolutions=result.transient_revolutions,
                              drift_window=result.drift_window,
                              static=static, steps_per_revolution=2 * result.steps_per_revolution,
                              regenerative=result.regeneration is not None)
    scale_p = np.maximum(np.abs(result.static_normal_force_n), 1.0)
    conv = {
        "dt_half_s": fine.dt_s,
        "min_normal_force_n_half_dt": fine.min_normal_force_n,
        "min_normal_force_rel_change": float(np.max(np.abs(fine.min_normal_force_n - result.min_normal_force_n)
                                                    / scale_p)),
        "max_drift_per_rev_m_half_dt": fine.max_drift_per_rev_m,
        "drift_change_m_per_rev": abs(fine.max_drift_per_rev_m - result.max_drift_per_rev_m),
        "stable_half_dt": fine.stable,
    }
    return replace(result, convergence=conv)


def _contact_arms_m(case: Case, setup: PassSetup, p_idx: int) -> np.ndarray:
    """(n_c, 3) contact positions from the centre of mass (the reference point of q)."""
    return case.fixture.positions_m - setup.masses[p_idx].center_of_mass_m


def _first_steady_revolution(transient_revolutions: int) -> int:
    """The first revolution at whose end a steady-state exit leaves the regenerative growth fit
    (:func:`~clampopt.checks.regeneration.growth_per_tooth`, revolutions from ``max(transient,
    n // 2)``) its three revolutions, and the contraction test three after the transient."""
    r = transient_revolutions + 3
    while (r + 1) - max(transient_revolutions, (r + 1) // 2, 1) < 3:
        r += 1
    return r


def simulate_nonlinear(case: Case, setup: PassSetup, position_index: int, clamp_forces_n, revolutions=None,
                       steps_per_tooth_or_dt=None, drift_tol_m: float = 1e-7, load_scale: float = 1.0,
                       constant_load=None, *, clamp_model: str = "locked", tangential_model: str = "elastic",
                       damping_model: str = "elastic", ramp_revolutions: float = 1.0,
                       transient_revolutions: int | None = None, drift_window: int | None = None,
                       dt_factor: float = 0.1, check_convergence: bool = False,
                       static: StaticSolution | None = None,
                       steps_per_revolution: int | None = None, regenerative: bool = True,
                       stop_at_failure: bool = False, stop_at_steady_state: bool = False) -> NonlinearResult:
    """Nonlinear time-domain check (docs/model.md Section 7, check 4) at one sampled tool position.

    ``revolutions``: default ``case.analysis.revolutions``. ``steps_per_tooth_or_dt``:
    None (step from ``dt_factor * 2/omega_max``, a whole number of steps per force
    sample), an int (steps per tooth period) or a float (time step in s, rounded down to a
    whole number of steps per revolution). ``constant_load`` (6,): a constant generalised
    force about the centre of mass instead of the cutting force (ramped like it).
    ``transient_revolutions``: revolutions excluded from the minimum force, slip and
    separation statistics (default ``ceil(ramp) + 4``, at most ``revolutions - 2``).
    ``drift_window``: revolutions over which the drift per revolution is averaged
    (default ``min(5, revolutions - transient - 1)``). ``static``: the static solution at
    the position, if already solved. ``steps_per_revolution`` overrides the step choice.
    ``check_convergence``: repeat at half the step and store the changes in
    ``result.convergence``. ``regenerative`` (default): the spindle–tool modes and the
    regenerative chip (:mod:`clampopt.checks.regeneration`); False (or a ``constant_load``):
    the kinematic drive of a chatter-free cut. ``stop_at_failure``: stop at the end of the
    first revolution after the transient in which a contact separates (the verdict is
    decided; the result then covers the revolutions computed: the search's oracle).
    ``stop_at_steady_state``: stop as soon as the periodic steady state is reached with the
    verdict "holds" (:func:`~clampopt.kernels.steady._steady`: no separation since the
    transient, each contact's slip a revolution settled or dying out, min / max P changing by
    at most 1 % of the static force and contracting, drift below a tenth of its tolerance, the
    regenerative defect decaying; docs/model.md 7.5); the drift is then
    averaged over the revolutions after the transient, and a truncated run whose verdict is
    not "holds" is run again to full length. See the module docstring for the model."""
    p_idx, mode = _check_options(setup, position_index, clamp_model, tangential_model, damping_model)
    fc = np.asarray(clamp_forces_n, float).ravel()
    n_rev, transient_revolutions, drift_window = _revolution_windows(case, revolutions, ramp_revolutions,
                                                                     transient_revolutions, drift_window)
    full_drift_window = drift_window
    problem = setup.problems[p_idx]
    if static is None:
        static = solve_static(problem, fc)
    regen_on = bool(regenerative) and constant_load is None and not setup.engagement[p_idx].in_air
    if setup.flexible:  # mode acceleration on the reduced workpiece (its own modes and damping)
        arb, k_c = modal_arbiter(case, setup, p_idx, static), static.stiffness_n_per_m
        omega_max = arb.omega_max_rad_per_s
    else:
        arb = None
        m, k, c, k_c = linear_matrices(setup, p_idx, static, case.damping)
        omega_max = _omega_max_rad_per_s(m, k)
    if regen_on:
        omega_max = max(omega_max, tool_omega_max_rad_per_s(case))
    spr, dt = _time_step_s(case, setup, omega_max, steps_per_tooth_or_dt, dt_factor, steps_per_revolution,
                           per_tooth=regen_on)
    wr = np.ascontiguousarray(setup.wrench[p_idx])
    cp = _contact_params(case, problem.laws, static, k_c, fc, mode, clamp_model)
    state0 = _initial_tangential_state(static, cp.k_pre, tangential_model)
    if regen_on:  # the tool force drives the cut: the kinematic table is not read (one zero row)
        load = np.zeros((1, setup.generalized_force.shape[2]))
    else:
        load = _drive_table(setup, p_idx, spr, load_scale, constant_load)

    n_steps = n_rev * spr
    ramp_steps = int(round(ramp_revolutions * spr))
    decimate = max(1, spr // setup.generalized_force.shape[1])
    rg = regen_system(case, setup, p_idx, spr, dt, load_scale) if regen_on else None
    if arb is None:
        a_vel, b_vel, v_inel_map = _velocity_update(m, k, c, k_c, wr, dt, damping_model)
        p0, const_force, initial_residual = _static_balance(cp, state0, wr, problem.gravity_wrench)
        system, flex = NonlinearSystem(a_vel, b_vel, wr, v_inel_map, np.ascontiguousarray(load), const_force), None
    else:  # the retained modes; equilibrium at q = 0 by the remainder's construction
        x0, p0 = _static_forces(cp, state0)
        initial_residual = problem.wrench @ x0 + problem.gravity_wrench  # the elastic forces: self-equilibrated
        system, flex, rg = arb.kernel_terms(dt, damping_model, load, x0, rg)
    arms = _contact_arms_m(case, setup, p_idx)
    stepping = NonlinearStepping(int(n_steps), int(spr), int(ramp_steps), int(decimate), float(dt),
                                 int(transient_revolutions) if stop_at_failure else -1)
    if stop_at_steady_state:
        stepping = stepping._replace(
            steady_transient_rev=int(transient_revolutions),
            steady_first_rev=_first_steady_revolution(int(transient_revolutions)),
            p_scale_n=np.maximum(np.abs(static.normal_force_n), 1.0),
            drift_window=int(drift_window), drift_tol_m=float(drift_tol_m),
            arm_m=float(np.max(np.linalg.norm(arms, axis=1), initial=0.0)), defect_floor_rel=DEFECT_FLOOR)
    histories = integrate_contact_nonlinear(system, stepping, cp, state0, p0, rg, flex)
    n_rev_done = histories[2].shape[0]  # fewer when stopped at a failure or in the steady state
    steady_stop = stop_at_steady_state and n_rev_done < n_rev
    if steady_stop:
        drift_window = min(drift_window, max(n_rev_done - transient_revolutions - 1, 1))
    result = _build_result(case, setup, p_idx, fc, static, histories, clamp_model=clamp_model,
                           tangential_model=tangential_model, damping_model=damping_model, dt_s=dt,
                           steps_per_rev=spr, revolutions=n_rev_done, ramp_revolutions=ramp_revolutions,
                           transient_revolutions=transient_revolutions, drift_window=drift_window,
                           omega_max_rad_per_s=omega_max, decimate=decimate, drift_tol_m=drift_tol_m,
                           initial_residual_n=initial_residual,
                           regeneration=None if rg is None else regeneration_summary(case, rg, histories,
                                                                                     transient_revolutions))
    if arb is not None:
        result = replace(result, retained_modes=arb.n_modes, reduced_size=arb.n_total, cutoff_hz=arb.cutoff_hz)
    if steady_stop and not result.separated and not result.stable:
        # a steady-state exit whose verdict does not hold on what was computed: the full run decides
        return simulate_nonlinear(case, setup, position_index, fc, revolutions, steps_per_tooth_or_dt, drift_tol_m,
                                  load_scale, constant_load, clamp_model=clamp_model,
                                  tangential_model=tangential_model, damping_model=damping_model,
                                  ramp_revolutions=ramp_revolutions, transient_revolutions=transient_revolutions,
                                  drift_window=full_drift_window, dt_factor=dt_factor,
                                  check_convergence=check_convergence, static=static,
                                  steps_per_revolution=steps_per_revolution, regenerative=regenerative,
                                  stop_at_failure=stop_at_failure)
    if not check_convergence:
        return result
    return _with_half_step_convergence(result, case, setup, static, load_scale, constant_load)


def simulate_pass_nonlinear(case: Case, setup: PassSetup, clamp_forces_n, positions=None,
                            **kwargs) -> NonlinearPassResult:
    """:func:`simulate_nonlinear` at several sampled positions (default: all of the
    setup's); keyword arguments are passed on."""
    idx = np.arange(setup.n_positions) if positions is None else np.atleast_1d(np.asarray(positions, int))
    results = tuple(simulate_nonlinear(case, setup, int(p), clamp_forces_n, **kwargs) for p in idx)
    return NonlinearPassResult(
        positions=idx,
        min_normal_force_n=np.stack([r.min_normal_force_n for r in results]),
        slip_per_rev_m=np.stack([r.slip_per_rev_m for r in results]),
        separation_events=np.stack([r.separation_events for r in results]),
        drift_per_rev_m=np.stack([r.drift_per_rev_m for r in results]),
        contact_drift_per_rev_m=np.stack([r.contact_drift_per_rev_m for r in results]),
        stable_at=np.array([r.stable for r in results]),
        results=results,
    )
