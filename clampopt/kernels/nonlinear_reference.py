"""Plain-numpy twins of the arbiter's compiled kernels (:mod:`clampopt.kernels.nonlinear`): the
same contact laws and central differences, vectorised over contacts and written for
reading, not speed; the tests hold the kernels to them."""

from __future__ import annotations

import numpy as np

from clampopt.kernels.contact import series_normal_force_reference
from clampopt.kernels.cutting import tool_force_reference
from clampopt.kernels.nonlinear import (CONE_TOLERANCE, TANGENTIAL_INCREMENTAL, TANGENTIAL_PRELOAD, ContactOutput,
                                       ContactParams, FlexTerms, NonlinearStepping, NonlinearSystem, RegenSystem,
                                       TangentialState)


def contact_forces_reference(d, d_prev, cp: ContactParams, state: TangentialState):
    """Numpy reference of :func:`contact_forces`, vectorised over contacts. Returns
    (new TangentialState, ContactOutput); the inputs are not modified."""
    dd = (np.asarray(d, float) - np.asarray(d_prev, float)).reshape(-1, 3)
    dz_total = np.asarray(d, float).reshape(-1, 3)[:, 2]
    p = np.where(cp.force_clamp, cp.clamp_force,
                 series_normal_force_reference(cp.delta - dz_total, cp.kappa, cp.lin))
    sep = p <= 0.0
    pp = np.where(sep, 1.0, p)
    soft = cp.c0 / np.cbrt(pp)
    k = 1.0 / (soft[:, None] + cp.c1)
    if cp.tangential_mode == TANGENTIAL_PRELOAD:
        k = np.where((cp.k_pre[:, 0] > 0.0)[:, None], cp.k_pre, k)
    if cp.tangential_mode == TANGENTIAL_INCREMENTAL:
        trial = state.q_t - k * dd[:, :2]
    else:
        trial = state.q_ref - k * (state.u_t + dd[:, :2])
    norm = np.sqrt(np.sum(trial * trial, axis=1))
    cap = cp.mu * p
    slipping = ~sep & (norm > cap * (1.0 + CONE_TOLERANCE))
    with np.errstate(divide="ignore", invalid="ignore"):
        returned = trial * np.where(slipping, cap / norm, 1.0)[:, None]
    slip_vec = np.where(slipping[:, None], (returned - trial) / k, 0.0)
    q = np.where(sep[:, None], 0.0, returned)
    q_ref = np.where(sep[:, None], 0.0, state.q_ref)
    u_t = np.where(sep[:, None], 0.0, (q_ref - q) / k)
    inel = np.zeros((len(p), 3))
    inel[:, :2] = np.where(sep[:, None], dd[:, :2], slip_vec)
    inel[:, 2] = np.where(sep | cp.force_clamp, dd[:, 2], 0.0)
    x = np.column_stack([q, np.where(sep, 0.0, p)])
    out = ContactOutput(x.ravel(), inel.ravel(), np.sqrt(np.sum(slip_vec**2, axis=1)), p)
    return TangentialState(q_ref, u_t, q), out


def integrate_contact_nonlinear_reference(sys: NonlinearSystem, stepping: NonlinearStepping, cp: ContactParams,
                                          state0: TangentialState, regen: RegenSystem | None = None,
                                          flex: FlexTerms | None = None):
    """Numpy reference of the state histories of :func:`integrate_contact_nonlinear`:
    returns (q (n_steps, 6) and local forces (n_steps, n_c, 3) at every step); with an
    active ``regen`` also the relative displacement (n_steps, 2) and the tool force
    (n_steps, 3) at every step. With an active ``flex`` (:class:`FlexTerms`) ``q`` are the
    retained modes and the history is their rigid-body motion ``flex.observe q``."""
    n_steps, dt = stepping.n_steps, stepping.dt_s
    rg = regen if regen is not None and regen.active else None
    fx = flex if flex is not None and flex.active else None
    q, v = np.zeros(sys.a_vel.shape[0]), np.zeros(sys.a_vel.shape[0])
    d_prev = np.zeros(sys.wrench.shape[1])
    inel_prev = np.zeros_like(d_prev)
    remainder, f_prev = np.zeros_like(d_prev), np.zeros(3)
    state = state0
    hist_q, hist_x, hist_r, hist_f = [], [], [], []
    if rg is not None:
        xt, vt = np.zeros(len(rg.tool_k)), np.zeros(len(rg.tool_k))
    for n in range(n_steps):
        scale = n / stepping.ramp_steps if n < stepping.ramp_steps else 1.0
        d = sys.wrench.T @ q
        if fx is not None:  # the quasi-static modes, from the step before's remainder and tool force
            d = d + fx.res_cc @ remainder + (fx.res_cf @ f_prev if rg is not None
                                             else scale * fx.res_load[n % fx.res_load.shape[0]])
        state, out = contact_forces_reference(d, d_prev, cp, state)
        if fx is not None:
            remainder = out.x - fx.x0 + fx.k_lin * d
        if rg is None:
            drive = scale * sys.load[n % sys.load.shape[0]]
        else:
            r = rg.tool_dir[:, :2].T @ xt - rg.wp_cut @ q
            if fx is not None:
                r = r - fx.res_tn @ remainder - fx.res_tf @ f_prev
            offset = r - hist_r[n - rg.delay_steps] if n >= rg.delay_steps else r
            phase = rg.omega_rad_per_s * (n % (stepping.steps_per_rev if rg.runout else rg.delay_steps)) * dt
            f_tool = scale * tool_force_reference(rg.tool, [phase], offset[None])[0]
            vt = rg.tool_a * vt + rg.tool_b * (rg.tool_dir @ f_tool - rg.tool_k * xt)
            drive = rg.force_map @ f_tool
            hist_r.append(r)
            hist_f.append(f_tool)
            f_prev = f_tool
        if fx is None:
            force = sys.const_force + drive + sys.wrench @ out.x
        else:
            force = sys.const_force + drive + sys.wrench @ remainder - fx.stiffness * q
        rhs = force + sys.v_inel_map @ ((1.5 * out.inel - 0.5 * inel_prev) / dt)
        inel_prev = out.inel
        hist_q.append(q.copy() if fx is None else fx.observe @ q)
        hist_x.append(out.x.reshape(-1, 3))
        v = sys.a_vel @ v + sys.b_vel @ rhs
        q = q + dt * v
        d_prev = d
        if rg is not None:
            xt = xt + dt * vt
    if rg is None:
        return np.array(hist_q), np.array(hist_x)
    return np.array(hist_q), np.array(hist_x), np.array(hist_r), np.array(hist_f)
