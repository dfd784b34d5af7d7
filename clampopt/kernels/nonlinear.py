"""Nonlinear contact forces and their central-difference integrator (docs/model.md
Section 7, check 4; the model is described in :mod:`clampopt.checks.nonlinear`).

Normal: ``P = P(delta - d_z)``, the inverse Hertz-in-series law
(:func:`clampopt.kernels.contact.series_force`), or the clamp force of a force-controlled
clamp. Tangential: springs ``k_t(P) = 1/(c0 P^(-1/3) + c1_j)`` with a radial return on the
friction cone ``|Q| <= mu P``. Integrator: ``(M + dt/2 C) v_(n+1/2) = (M - dt/2 C) v_(n-1/2)
+ dt (F(q_n) + C v_inel)``, ``q_(n+1) = q_n + dt v_(n+1/2)``, i.e.
``v_(n+1/2) = a_vel v_(n-1/2) + b_vel rhs``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from clampopt.kernels.contact import series_force, series_root_warm
from clampopt.kernels.cutting import ToolParams, tool_force
from clampopt.kernels.steady import _steady

#: relative tolerance on the friction cone before a trial force counts as slipping
#: (the static solution lies on the cone to the solver's round-off)
CONE_TOLERANCE = 1e-10

#: tangential spring laws, the ``ContactParams.tangential_mode`` index (the order of
#: :data:`clampopt.checks.nonlinear.TANGENTIAL_MODELS`; numba compiles these module-level
#: ints as constants)
TANGENTIAL_ELASTIC = 0  # Q = q_ref - k_t(P) u_t
TANGENTIAL_INCREMENTAL = 1  # Q_n+1 = Q_n - k_t(P) dd (rate form)
TANGENTIAL_SECANT = 2  # as elastic, reference the unloaded contact
TANGENTIAL_PRELOAD = 3  # as elastic, k_t at the static preload


class ContactParams(NamedTuple):
    """Per-contact constants of the nonlinear contact laws (arrays over n_c contacts)."""

    tangential_mode: int  # TANGENTIAL_ELASTIC, _INCREMENTAL, _SECANT or _PRELOAD
    k_pre: np.ndarray  # (n_c, 2) tangential stiffness at the static preload
    delta: np.ndarray  # (n_c,) static normal approach, m
    kappa: np.ndarray  # (n_c,) normal power-law compliance (Hertz kappa; 0: linear law)
    lin: np.ndarray  # (n_c,) normal linear compliance, m/N
    c0: np.ndarray  # (n_c,) tangential power-law compliance (Mindlin c0; 0: linear law)
    c1: np.ndarray  # (n_c, 2) tangential linear compliance, m/N
    mu: np.ndarray  # (n_c,) friction coefficient
    force_clamp: np.ndarray  # (n_c,) bool: force-controlled clamp
    clamp_force: np.ndarray  # (n_c,) its force, N


class TangentialState(NamedTuple):
    """Tangential state per contact (n_c, 2), updated in place."""

    q_ref: np.ndarray  # reference tangential force
    u_t: np.ndarray  # elastic tangential displacement from the reference state
    q_t: np.ndarray  # current tangential force (incremental mode)


class ContactOutput(NamedTuple):
    """Outputs of one contact-force evaluation, filled in place."""

    x: np.ndarray  # (3 n_c,) local forces (Q_x, Q_y, P) per contact
    inel: np.ndarray  # (3 n_c,) inelastic local displacement increments of the step
    slip: np.ndarray  # (n_c,) slip magnitude of the step
    p: np.ndarray  # (n_c,) normal forces


class NonlinearSystem(NamedTuple):
    """Matrices of the rigid workpiece's central-difference step."""

    a_vel: np.ndarray  # (6, 6) (M + dt/2 C)^-1 (M - dt/2 C)
    b_vel: np.ndarray  # (6, 6) dt (M + dt/2 C)^-1
    wrench: np.ndarray  # (6, 3 n_c) local forces -> generalised force; its transpose q -> d
    v_inel_map: np.ndarray  # (6, 3 n_c) C K^-1 W diag(k): inelastic rate -> damping force
    load: np.ndarray  # (n_load, 6) periodic drive table, one row a step
    const_force: np.ndarray  # (6,) constant generalised force (minus the weight's balance)


class NonlinearStepping(NamedTuple):
    """Steps and histories of the integration."""

    n_steps: int
    steps_per_rev: int
    ramp_steps: int  # linear load ramp, 0 = none
    decimate: int  # history every ``decimate`` steps
    dt_s: float
    stop_after_rev: int = -1  # >= 0: stop at the end of the first revolution from this one with a separation
    # steady-state exit (:func:`_steady`): >= 0 the entry transient's revolutions; the run may
    # stop at the end of a revolution r >= steady_first_rev that has reached its periodic state
    steady_transient_rev: int = -1
    steady_first_rev: int = 0
    steady_rel_tol: float = 1e-2  # change of min / max P (and slip) per revolution, relative
    p_scale_n: np.ndarray = np.ones(1)  # (n_c,) force scale of each contact (its static P, >= 1 N)
    drift_window: int = 1  # revolutions of the drift average (as the verdict's)
    drift_tol_m: float = 0.0  # the verdict's drift tolerance per revolution
    arm_m: float = 0.0  # largest distance of a contact from the reference point of q
    defect_floor_rel: float = 0.0  # regenerative defect below this times max |r|: settled


class RegenSystem(NamedTuple):
    """The regenerative cut of the arbiter (docs/model.md Section 7, check 4, regenerative
    chip): the spindle–tool modes and the chip from the relative tool–workpiece displacement
    at the cutting point now and one tooth period ago. ``active`` False: the kinematic drive
    table of :class:`NonlinearSystem` instead (the arbiter without regeneration).

    Relative displacement (pass frame x_p, y_p) ``r = sum_m dir_m[:2] x_m - wp_cut q``; the
    force on the tool ``F = tool_force(Omega t, r(t) - r(t - T))`` (pass frame, zero for a tooth
    whose chip is <= 0); the workpiece receives ``force_map F``, tool mode ``m`` ``dir_m . F``.
    Each tool mode advances by the same central differences as the workpiece:
    ``v_(n+1/2) = a_t v_(n-1/2) + b_t (dir . F - k_t x_n)``, ``x_(n+1) = x_n + dt v_(n+1/2)``."""

    active: bool
    tool: ToolParams
    omega_rad_per_s: float  # spindle speed
    wp_cut: np.ndarray  # (2, 6) q -> pass-frame (x, y) displacement of the workpiece at the cutting point
    force_map: np.ndarray  # (6, 3) pass-frame force on the tool -> generalised force on the workpiece
    tool_dir: np.ndarray  # (n_m, 3) pass-frame direction of each tool mode
    tool_a: np.ndarray  # (n_m,) (m - dt/2 c) / (m + dt/2 c)
    tool_b: np.ndarray  # (n_m,) dt / (m + dt/2 c)
    tool_k: np.ndarray  # (n_m,) stiffness, N/m
    delay_steps: int  # tooth period in steps
    runout: bool  # the kinematic force is periodic over the revolution, not the tooth period


class FlexTerms(NamedTuple):
    """The flexible workpiece in the arbiter by mode acceleration (docs/model.md 7.5, *The
    flexible workpiece*): the integrator's coordinates ``q`` are the retained modes ``eta`` of
    the reduced workpiece on its linearised contacts (mass-normalised, ``K Phi = M Phi Lambda``);
    the modes above the cut-off respond quasi-statically through the residual flexibility
    ``R = K^-1 - Phi Lambda^-1 Phi^T``. The contacts act by their remainder over the linearised
    law, ``n = x(d) - x0 + k_lin d`` (zero while they behave linearly), so that

        eta'' + Z eta' + Lambda eta = B^T n + Phi^T g,   d = B eta + G n + W^T R g,

    ``B = W^T Phi``, ``G = W^T R W``, ``g`` the cutting force. ``n`` and (regenerative) the tool
    force enter the quasi-static part from the step before: a fixed-point iteration over the
    steps whose factor, ``G diag(dn/dd)``, stays below one (``W^T K^-1 W <= diag(k_lin)^-1``).
    ``active`` False: the rigid body (the contact forces themselves, no structural stiffness)."""

    active: bool
    stiffness: np.ndarray  # (n_q,) Lambda, the retained modes' stiffness (their a_vel, b_vel: diagonal)
    x0: np.ndarray  # (3 n_c,) local contact forces at the static state
    k_lin: np.ndarray  # (3 n_c,) their linearised stiffness (local), N/m
    res_cc: np.ndarray  # (3 n_c, 3 n_c) G: contact displacement per contact remainder (residual)
    res_load: np.ndarray  # (n_load, 3 n_c) residual contact displacement of each drive row
    res_cf: np.ndarray  # (3 n_c, 3) residual contact displacement per tool force (pass frame)
    res_tn: np.ndarray  # (2, 3 n_c) residual workpiece displacement at the cut per contact remainder
    res_tf: np.ndarray  # (2, 3) ... per tool force
    observe: np.ndarray  # (6, n_q) the rigid-body motion (about the centre of mass) of the modes


def no_flex() -> FlexTerms:
    """An inactive :class:`FlexTerms` (the rigid workpiece)."""
    z2 = np.zeros((0, 0))
    return FlexTerms(False, np.zeros(0), np.zeros(0), np.zeros(0), z2, z2, z2, z2, z2, z2)


def no_regeneration(n_c: int = 0) -> RegenSystem:
    """An inactive :class:`RegenSystem` (the arbiter driven by the kinematic table)."""
    z = np.zeros(0)
    tool = ToolParams(0.0, 1, z, z, np.zeros((0, 2)), np.zeros(1), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False)
    return RegenSystem(False, tool, 0.0, np.zeros((2, 6)), np.zeros((6, 3)), np.zeros((0, 3)), z, z, z, 1, False)


@njit(cache=True)
def contact_forces(d, d_prev, cp, state, out):
    """Local contact forces at local displacements d (3 n_c) from d_prev, Newton's method
    for each Hertz law warm-started from ``out.p`` (the previous forces).

    Modes TANGENTIAL_ELASTIC, TANGENTIAL_SECANT and TANGENTIAL_PRELOAD use ``Q = q_ref - k_t
    u_t`` (``k_t`` at the current P; at the static preload ``k_pre`` for TANGENTIAL_PRELOAD
    where that is non-zero); TANGENTIAL_INCREMENTAL updates the force ``q_t`` itself,
    ``Q_trial = Q_n - k_t(P) dd``."""
    root = np.zeros(out.p.shape[0])
    for i in range(root.shape[0]):
        if out.p[i] > 0.0:
            root[i] = np.cbrt(out.p[i])
    _contact_forces(d, d_prev, cp, state, out, root)


@njit(cache=True)
def _contact_forces(d, d_prev, cp, state, out, root_prev):
    """:func:`contact_forces` with the previous forces' cube roots ``root_prev`` (n_c,; 0 for
    none), updated in place: the integrator's form, which takes no cube root for the warm
    start, none for a force clamp after its first step and none for a linear law without a
    power-law tangential term. The tangential compliance ``c = c0 P^(-1/3) + c1`` is formed
    once and multiplies (``u_t = (q_ref - Q) c``), one division a direction for ``k_t = 1/c``."""
    q_ref, u_t, q_t = state.q_ref, state.u_t, state.q_t
    x, inel, slip = out.x, out.inel, out.slip
    mode = cp.tangential_mode
    n_c = cp.delta.shape[0]
    for i in range(n_c):
        j = 3 * i
        dx = d[j] - d_prev[j]
        dy = d[j + 1] - d_prev[j + 1]
        dz = d[j + 2] - d_prev[j + 2]
        inel[j] = 0.0
        inel[j + 1] = 0.0
        inel[j + 2] = 0.0
        slip[i] = 0.0
        power = cp.c0[i] != 0.0  # k_t needs P^(-1/3)
        if cp.force_clamp[i]:
            p = cp.clamp_force[i]
            if power and root_prev[i] <= 0.0 and p > 0.0:
                root_prev[i] = np.cbrt(p)
            root = root_prev[i]
            inel[j + 2] = dz
        elif cp.kappa[i] == 0.0:  # a linear law
            p = series_force(cp.delta[i] - d[j + 2], 0.0, cp.lin[i])
            root = np.cbrt(p) if power and p > 0.0 else 0.0
        else:  # a Hertz law: P^(1/3) is what Newton's method solves for
            root = series_root_warm(cp.delta[i] - d[j + 2], cp.kappa[i], cp.lin[i], root_prev[i])
            root_prev[i] = root
            p = root * root * root
        out.p[i] = p
        if p <= 0.0:
            # separated: no force; a later contact starts from an unloaded reference
            q_t[i, 0] = 0.0
            q_t[i, 1] = 0.0
            q_ref[i, 0] = 0.0
            q_ref[i, 1] = 0.0
            u_t[i, 0] = 0.0
            u_t[i, 1] = 0.0
            inel[j] = dx
            inel[j + 1] = dy
            inel[j + 2] = dz
            x[j] = 0.0
            x[j + 1] = 0.0
            x[j + 2] = 0.0
            continue
        if mode == TANGENTIAL_PRELOAD and cp.k_pre[i, 0] > 0.0:
            kx = cp.k_pre[i, 0]
            ky = cp.k_pre[i, 1]
            cx = 1.0 / kx
            cy = 1.0 / ky
        else:
            soft = cp.c0[i] / root if power else 0.0
            cx = soft + cp.c1[i, 0]
            cy = soft + cp.c1[i, 1]
            kx = 1.0 / cx
            ky = 1.0 / cy
        if mode == TANGENTIAL_INCREMENTAL:
            tx = q_t[i, 0] - kx * dx
            ty = q_t[i, 1] - ky * dy
        else:
            tx = q_ref[i, 0] - kx * (u_t[i, 0] + dx)
            ty = q_ref[i, 1] - ky * (u_t[i, 1] + dy)
        norm = math.sqrt(tx * tx + ty * ty)
        cap = cp.mu[i] * p
        if norm > cap * (1.0 + CONE_TOLERANCE):
            f = cap / norm
            nx = tx * f
            ny = ty * f
            sx = (nx - tx) * cx
            sy = (ny - ty) * cy
            inel[j] = sx
            inel[j + 1] = sy
            slip[i] = math.sqrt(sx * sx + sy * sy)
            tx = nx
            ty = ny
        q_t[i, 0] = tx
        q_t[i, 1] = ty
        u_t[i, 0] = (q_ref[i, 0] - tx) * cx
        u_t[i, 1] = (q_ref[i, 1] - ty) * cy
        x[j] = tx
        x[j + 1] = ty
        x[j + 2] = p


def integrate_contact_nonlinear(sys, stepping, cp, state0, p_init, regen=None, flex=None):
    """Central-difference integration from rest at q = 0 with the tangential state
    ``state0`` (copied) and normal forces ``p_init``; returns histories (q, local forces,
    decimated) and per-revolution statistics (min and max P, slip, separation events,
    mean position). ``regen`` (:class:`RegenSystem`): the regenerative cut instead of the
    kinematic drive table; then also (:func:`_integrate` outputs 8-12) the per-revolution
    regeneration statistics and the decimated relative displacement and tool force.
    ``stepping.stop_after_rev >= 0``: the run stops at the end of the first revolution from
    that one in which a contact separates (the verdict is decided);
    ``stepping.steady_transient_rev >= 0``: it stops at the end of the first revolution in
    which the periodic steady state is reached with the verdict "holds" (:func:`_steady`). The
    outputs then cover the revolutions computed. ``flex`` (:class:`FlexTerms`): ``q`` are the
    flexible workpiece's retained modes; the histories and mean positions are then their
    rigid-body motion (``flex.observe q``)."""
    flex = no_flex() if flex is None else flex
    rg = no_regeneration() if regen is None else regen
    out = (_integrate_flexible if flex.active else _integrate)(sys, stepping, cp, state0, p_init, rg, flex)
    n_done = int(out[12])
    if n_done < stepping.n_steps:  # stopped early: the revolutions and history samples computed
        n_rev = (n_done + stepping.steps_per_rev - 1) // stepping.steps_per_rev
        n_hist = (n_done + stepping.decimate - 1) // stepping.decimate
        out = tuple(a[:n_hist] for a in out[:2]) + tuple(a[:n_rev] for a in out[2:10]) + tuple(
            a[:n_hist] for a in out[10:12]) + (n_done,)
    return out[:12] if regen is not None and regen.active else out[:7]


@njit(cache=True)
def _integrate(sys, stepping, cp, state0, p_init, rg, fx):
    """:func:`_loop` for the rigid body: its 6 coordinates a compile-time constant (the loops
    unrolled: 13 % faster than a count known at run time)."""
    return _loop(sys, stepping, cp, state0, p_init, rg, fx, 6)


@njit(cache=True)
def _integrate_flexible(sys, stepping, cp, state0, p_init, rg, fx):
    """:func:`_loop` for the flexible workpiece's retained modes (:class:`FlexTerms`)."""
    return _loop(sys, stepping, cp, state0, p_init, rg, fx, 0)


@njit(cache=True)
def _observe(observe, q, u6):
    """``u6 = observe q``: the flexible workpiece's rigid-body motion (:class:`FlexTerms`)."""
    for a in range(6):
        u6[a] = 0.0
    for b in range(q.shape[0]):
        qb = q[b]
        for a in range(6):
            u6[a] += observe[a, b] * qb


@njit(cache=True)
def _observe_sum(observe, q_sum, mean_q, r):
    """``mean_q[r] = observe q_sum`` (the revolution's sum of the rigid-body motion, linear in
    ``q``) and ``q_sum`` reset: six dot products a revolution instead of a step."""
    for a in range(6):
        s = 0.0
        for b in range(q_sum.shape[0]):
            s += observe[a, b] * q_sum[b]
        mean_q[r, a] = s
    for b in range(q_sum.shape[0]):
        q_sum[b] = 0.0


@njit(cache=True, inline="always")
def _loop(sys, stepping, cp, state0, p_init, rg, fx, n_fixed):
    """:func:`integrate_contact_nonlinear`'s loop. Regeneration statistics per revolution:
    the largest ``|r(t) - r(t - T)|`` (tooth-period defect, the regenerative chip offset), the
    largest ``|r(t) - r(t - T_rev)|`` (revolution defect) and the steps at which an engaged
    tooth with a positive kinematic chip has none (jumped out of the cut)."""
    n_steps = stepping.n_steps
    steps_per_rev = stepping.steps_per_rev
    ramp_steps = stepping.ramp_steps
    decimate = stepping.decimate
    dt = stepping.dt_s
    a_vel, b_vel, wrench, v_inel_map = sys.a_vel, sys.b_vel, sys.wrench, sys.v_inel_map
    load, const_force = sys.load, sys.const_force
    n_dof = n_fixed if n_fixed > 0 else a_vel.shape[0]  # 6 (rigid) or the retained modes
    n_c = cp.delta.shape[0]
    n3 = 3 * n_c
    n_rev = (n_steps + steps_per_rev - 1) // steps_per_rev
    n_hist = (n_steps + decimate - 1) // decimate
    hist_q = np.zeros((n_hist, 6))
    hist_x = np.zeros((n_hist, n_c, 3))
    min_p = np.full((n_rev, n_c), np.inf)
    max_p = np.full((n_rev, n_c), -np.inf)
    slip_rev = np.zeros((n_rev, n_c))
    sep_rev = np.zeros((n_rev, n_c), np.int64)
    mean_q = np.zeros((n_rev, 6))
    q = np.zeros(n_dof)
    v = np.zeros(n_dof)
    d = np.zeros(n3)
    d_prev = np.zeros(n3)
    out = ContactOutput(np.zeros(n3), np.zeros(n3), np.zeros(n_c), np.zeros(n_c))
    x, inel, slip, p_now = out.x, out.inel, out.slip, out.p
    inel_prev = np.zeros(n3)
    rate = np.zeros(n3)
    p_prev = np.zeros(n_c)
    state = TangentialState(state0.q_ref.copy(), state0.u_t.copy(), state0.q_t.copy())
    force = np.zeros(n_dof)
    rhs = np.zeros(n_dof)
    vn = np.zeros(n_dof)
    root = np.zeros(n_c)  # P^(1/3) of the last step: Newton's warm start (0: the cold start)
    nrem = np.zeros(n3)  # flexible: the contacts' remainder over their linearised law (FlexTerms)
    u6 = np.zeros(6)  # the rigid-body motion recorded
    q_sum = np.zeros(n_dof)  # flexible: the revolution's sum of the modes (mean_q = observe q_sum)
    for i in range(n_c):
        p_prev[i] = p_init[i]
    inv_dt = 1.0 / dt
    n_load = load.shape[0]
    # transposed copies: every matrix-vector product runs over contiguous columns
    wrench_t = np.ascontiguousarray(wrench.T)
    v_inel_t = np.ascontiguousarray(v_inel_map.T)
    res_cc_t = np.ascontiguousarray(fx.res_cc.T)
    res_cf_t = np.ascontiguousarray(fx.res_cf.T)
    # regenerative cut: tool modes, the relative displacement over one revolution (ring buffer)
    n_m = rg.tool_dir.shape[0]
    xt = np.zeros(n_m)
    vt = np.zeros(n_m)
    ring = np.zeros((steps_per_rev if rg.active else 1, 2))
    f_tool = np.zeros(3)
    tooth_defect = np.zeros(n_rev)
    rev_defect = np.zeros(n_rev)
    out_of_cut = np.zeros(n_rev, np.int64)
    hist_r = np.zeros((n_hist if rg.active else 0, 2))
    hist_f = np.zeros((n_hist if rg.active else 0, 3))
    n_done = n_steps
    r_max = 0.0
    for n in range(n_steps):
        # local contact displacements d = W^T q: column by column (independent lanes, the
        # same order of summation per entry as the row-wise dot products)
        for k in range(n3):
            d[k] = 0.0
        for a in range(n_dof):
            qa = q[a]
            for k in range(n3):
                d[k] += wrench[a, k] * qa
        scale = 1.0
        if ramp_steps > 0 and n < ramp_steps:
            scale = n / ramp_steps
        row = n % n_load
        if fx.active:  # the quasi-static modes: the remainder and the tool force of the step before
            for j in range(n3):
                nj = nrem[j]
                for k in range(n3):
                    d[k] += res_cc_t[j, k] * nj
            if rg.active:
                for c in range(3):
                    fc = f_tool[c]
                    for k in range(n3):
                        d[k] += res_cf_t[c, k] * fc
            else:
                for k in range(n3):
                    d[k] += scale * fx.res_load[row, k]
        _contact_forces(d, d_prev, cp, state, out, root)
        if fx.active:
            for k in range(n3):
                nrem[k] = x[k] - fx.x0[k] + fx.k_lin[k] * d[k]
        r = n // steps_per_rev
        if rg.active:
            rx = 0.0
            ry = 0.0
            for m in range(n_m):
                rx += rg.tool_dir[m, 0] * xt[m]
                ry += rg.tool_dir[m, 1] * xt[m]
            for a in range(n_dof):
                rx -= rg.wp_cut[0, a] * q[a]
                ry -= rg.wp_cut[1, a] * q[a]
            if fx.active:
                for k in range(n3):
                    rx -= fx.res_tn[0, k] * nrem[k]
                    ry -= fx.res_tn[1, k] * nrem[k]
                for c in range(3):
                    rx -= fx.res_tf[0, c] * f_tool[c]
                    ry -= fx.res_tf[1, c] * f_tool[c]
            r_size = math.sqrt(rx * rx + ry * ry)
            if r_size > r_max:
                r_max = r_size
            slot = n % steps_per_rev
            back = (n - rg.delay_steps) % steps_per_rev
            ox = rx - ring[back, 0] if n >= rg.delay_steps else rx
            oy = ry - ring[back, 1] if n >= rg.delay_steps else ry
            if n >= steps_per_rev:
                e = math.sqrt((rx - ring[slot, 0]) ** 2 + (ry - ring[slot, 1]) ** 2)
                if e > rev_defect[r]:
                    rev_defect[r] = e
            e = math.sqrt(ox * ox + oy * oy)
            if e > tooth_defect[r]:
                tooth_defect[r] = e
            ring[slot, 0] = rx
            ring[slot, 1] = ry
            # the phase within the force's period (tooth; revolution with runout): periodic to the bit
            phase = rg.omega_rad_per_s * (n % (steps_per_rev if rg.runout else rg.delay_steps)) * dt
            out_of_cut[r] += tool_force(phase, rg.tool, scale, ox, oy, f_tool)
            for m in range(n_m):
                fm = rg.tool_dir[m, 0] * f_tool[0] + rg.tool_dir[m, 1] * f_tool[1] + rg.tool_dir[m, 2] * f_tool[2]
                vt[m] = rg.tool_a[m] * vt[m] + rg.tool_b[m] * (fm - rg.tool_k[m] * xt[m])
            if n % decimate == 0:
                h = n // decimate
                hist_r[h, 0] = rx
                hist_r[h, 1] = ry
                for c in range(3):
                    hist_f[h, c] = f_tool[c]
        for a in range(n_dof):
            s = const_force[a]
            if rg.active:
                for c in range(3):
                    s += rg.force_map[a, c] * f_tool[c]
            else:
                s += scale * load[row, a]
            force[a] = s
        contact = nrem if fx.active else x  # flexible: the remainder; rigid: the forces
        for k in range(n3):
            ck = contact[k]
            for a in range(n_dof):
                force[a] += wrench_t[k, a] * ck
        if fx.active:
            for a in range(n_dof):
                force[a] -= fx.stiffness[a] * q[a]  # the modes' Lambda: diagonal
        # elastic-motion damping: add C v_inel, v_inel = K^-1 W diag(k) (inelastic rate).
        # The increments of the last two steps are rates at n - 1/2 and n - 3/2; the
        # damping acts at n: extrapolate (second order)
        moving = False  # any inelastic rate (slip, separation, a force clamp's stroke)
        for k in range(n3):
            rate[k] = (1.5 * inel[k] - 0.5 * inel_prev[k]) * inv_dt
            inel_prev[k] = inel[k]
            if rate[k] != 0.0:
                moving = True
        for a in range(n_dof):
            rhs[a] = force[a]
        if moving:
            for k in range(n3):
                rk = rate[k]
                for a in range(n_dof):
                    rhs[a] += v_inel_t[k, a] * rk
        if fx.active:  # mass-normalised modes, modal damping: diagonal
            for a in range(n_dof):
                vn[a] = a_vel[a, a] * v[a] + b_vel[a, a] * rhs[a]
        else:
            for a in range(n_dof):
                s = 0.0
                for b in range(n_dof):
                    s += a_vel[a, b] * v[b] + b_vel[a, b] * rhs[b]
                vn[a] = s
        # statistics of the state at step n
        for i in range(n_c):
            p = p_now[i]
            if p < min_p[r, i]:
                min_p[r, i] = p
            if p > max_p[r, i]:
                max_p[r, i] = p
            slip_rev[r, i] += slip[i]
            if p <= 0.0 and p_prev[i] > 0.0:
                sep_rev[r, i] += 1
            p_prev[i] = p
        if fx.active:  # the revolution's sum of q; its rigid-body mean when the revolution ends
            for a in range(n_dof):
                q_sum[a] += q[a]
        else:
            for a in range(6):
                mean_q[r, a] += q[a]
        if n % decimate == 0:
            h = n // decimate
            if fx.active:
                _observe(fx.observe, q, u6)
            else:
                for a in range(6):
                    u6[a] = q[a]
            for a in range(6):
                hist_q[h, a] = u6[a]
            for i in range(n_c):
                for c in range(3):
                    hist_x[h, i, c] = x[3 * i + c]
        # advance
        for k in range(n3):
            d_prev[k] = d[k]
        for a in range(n_dof):
            v[a] = vn[a]
            q[a] += dt * vn[a]
        for m in range(n_m):
            xt[m] += dt * vt[m]
        if (n + 1) % steps_per_rev == 0:
            if fx.active:
                _observe_sum(fx.observe, q_sum, mean_q, r)
            if stepping.stop_after_rev >= 0 and r >= stepping.stop_after_rev:
                separated = False
                for i in range(n_c):
                    if sep_rev[r, i] > 0 or min_p[r, i] <= 0.0:
                        separated = True
                if separated:
                    n_done = n + 1
                    break
            if _steady(r, stepping, min_p, max_p, slip_rev, sep_rev, mean_q, rg.active,
                       rev_defect if rg.runout else tooth_defect, out_of_cut, r_max):
                n_done = n + 1
                break
    if fx.active and n_done % steps_per_rev != 0:  # the last revolution, cut short
        _observe_sum(fx.observe, q_sum, mean_q, (n_done - 1) // steps_per_rev)
    for r in range(n_rev):
        count = min(steps_per_rev, n_done - r * steps_per_rev)
        if count > 0:
            for a in range(6):
                mean_q[r, a] /= count
    return (hist_q, hist_x, min_p, max_p, slip_rev, sep_rev, mean_q, tooth_defect, rev_defect, out_of_cut,
            hist_r, hist_f, n_done)
