"""Forced vibration of the fixtured workpiece over a pass (docs/model.md Section 4-6, 9).

Two routes:

* **Steady state** (the optimiser's route): in a chatter-free cut the steady response is
  periodic and the regenerative chip term vanishes, so the response is the kinematic force's
  harmonics times the frequency response ``H(k w) = (K - (k w)^2 M + i k w C)^-1``, at each
  sampled tool position with that moment's mass properties and contact preloads.
* **Time domain**: the coupled workpiece + spindle–tool state equation, integrated with its
  exact discretisation over a fixed step ``T / N_s`` (first-order-hold on the force), with
  the chip thickness regenerated over the tooth period (a whole number of steps) and an
  entry transient.

Everything that does not depend on the clamp forces (geometry, mass properties, force
harmonics, wrench matrices) is computed once per pass in :class:`PassSetup`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.kernels.timedomain import PassMatrices, Stepping, integrate_linear_pass
from clampopt.model.case import Case
from clampopt.model.cutting import pass_frame, position_cutting_force, revolution_times, tool_params
from clampopt.model.dynamics import mass_matrix
from clampopt.model.fixture import wrench_matrix
from clampopt.model.statics import solve_static, static_problem
from clampopt.registry import PASS_SOURCES


def skew(v) -> np.ndarray:
    """Cross-product matrix [v]x with [v]x w = v x w; vectorised over leading axes."""
    v = np.asarray(v, float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def point_map(arm_m) -> np.ndarray:
    """(3, 6) map of a rigid motion (u, theta) to the displacement of a point at ``arm``
    from the centre of mass: u + theta x arm = [I, -[arm]x] q. Its transpose maps a force at
    the point to the generalised force [F ; arm x F]."""
    arm = np.asarray(arm_m, float)
    return np.concatenate([np.broadcast_to(np.eye(3), arm.shape[:-1] + (3, 3)), -skew(arm)], axis=-1)


@dataclass(frozen=True)
class PassSetup:
    """Clamp-force independent data of one pass, at ``n_pos`` sampled tool positions."""

    pass_index: int
    fronts_m: np.ndarray  # (n_pos,) position along the pass (stripes: the cut-front coordinate)
    tool_position_m: np.ndarray  # (n_pos, 3) cutting point
    masses: tuple  # MassProperties per position
    mass_matrix: np.ndarray  # (n_pos, 6, 6)
    wrench: np.ndarray  # (n_pos, 6, 3 n_c), about each position's centre of mass
    problems: tuple  # StaticProblem per position
    time_s: np.ndarray  # (n_t,) one spindle revolution
    force_n: np.ndarray  # (n_t, 3) kinematic force on the workpiece, workpiece frame, at the position of the largest
    generalized_force: np.ndarray  # (n_pos, n_t, 6) about the centre of mass
    harmonic_index: np.ndarray  # (n_h,) spindle-frequency multiples kept (0 = mean)
    force_harmonics: np.ndarray  # (n_pos, n_h, 6) complex, rfft coefficients / n_t
    spindle_omega_rad_per_s: float
    axial_depth_m: float  # the deepest cut of the pass
    position_force_n: np.ndarray | None = None  # (n_pos, n_t, 3) the kinematic force at every position
    frames: np.ndarray | None = None  # (n_pos, 3, 3) pass frame rows x_p, y_p, z_p at every position
    engagement: tuple = ()  # clampopt.toolpath.source.Engagement per position
    static_knots: np.ndarray | None = None  # positions solved exactly by static_along_pass (default: ends)
    # a flexible workpiece (clampopt.fe.decision): q are its reduced coordinates (r of them), the
    # arrays above are (n_pos, r, r), (n_pos, r, 3 n_c), (n_pos, n_t, r), (n_pos, n_h, r)
    stiffness_matrix: np.ndarray | None = None  # (r, r) the workpiece's own stiffness (None: rigid body)
    rigid_coordinates: np.ndarray | None = None  # (n_pos, r, 6) rigid-body motions about each CoM
    cut_maps: np.ndarray | None = None  # (n_pos, 3, r) workpiece displacement where the cutting force acts
    workpiece: object | None = None  # clampopt.fe.reduction.ReducedWorkpiece

    @property
    def n_positions(self) -> int:
        return len(self.fronts_m)

    @property
    def flexible(self) -> bool:
        return self.stiffness_matrix is not None

    def cut_point_map(self, position_index: int) -> np.ndarray:
        """(3, n_q): the workpiece's displacement (global) at the cutting point of a position per
        generalised coordinate; its transpose maps a force there to the generalised force."""
        p = int(position_index)
        if self.cut_maps is not None:
            return self.cut_maps[p]
        return point_map(self.tool_position_m[p] - self.masses[p].center_of_mass_m)

    def rigid_mass(self) -> np.ndarray:
        """(n_pos, 6, n_q): ``R^T M``, the inertial wrench about the centre of mass per unit
        generalised acceleration (the mass matrix itself for the rigid body)."""
        if self.rigid_coordinates is None:
            return self.mass_matrix
        return np.matmul(self.rigid_coordinates.transpose(0, 2, 1), self.mass_matrix)

    def rigid_wrench(self, generalized: np.ndarray) -> np.ndarray:
        """A generalised force (n_pos, ..., n_q) as the wrench about the centre of mass
        (n_pos, ..., 6): ``R^T Q`` (itself for the rigid body)."""
        if self.rigid_coordinates is None:
            return generalized
        shape = generalized.shape
        flat = generalized.reshape(shape[0], -1, shape[-1])
        return np.matmul(flat, self.rigid_coordinates).reshape(shape[:-1] + (6,))


def require_rigid_setup(setup: PassSetup, what: str) -> None:
    """Raise ``ValueError`` for a flexible set-up in a computation written for the 6-DOF rigid
    body (the time domain, the screens): the flexible workpiece's commands take other routes
    before they get here (the arbiter by mode acceleration, :mod:`clampopt.checks.nonlinear_flexible`)."""
    if setup.flexible:
        raise ValueError(f"{what} integrates the rigid body: not available on the flexible workpiece's set-up")


def position_frame(case: Case, setup: PassSetup, position_index: int) -> np.ndarray:
    """(3, 3) pass-frame rows x_p, y_p, z_p at a sampled position: the source's (a program's
    feed direction) or, without per-position frames, the tool path's."""
    if setup.frames is not None:
        return np.asarray(setup.frames[position_index], float)
    return pass_frame(case.tool_path.pass_direction, case.tool_path.stripe_direction,
                      case.cutting.down_milling).rotation


def pass_setup(case: Case, pass_index: int, spacing_m: float | None = None,
               steps_per_tooth: int | None = None, harmonics: int | None = None) -> PassSetup:
    """Precompute a pass: sampled positions (start and end included, spacing at most
    ``spacing_m``) with their mass properties, pass frames and engagement from the tool-path
    source (looked up in :data:`clampopt.registry.PASS_SOURCES`), wrenches, the kinematic
    force at every position and its harmonics."""
    an = case.analysis
    spacing = spacing_m if spacing_m is not None else an.sample_spacing_m
    n_s = steps_per_tooth or an.steps_per_tooth
    n_harm = harmonics or an.harmonics
    samples = PASS_SOURCES.get(case.tool_path.source)(case, pass_index, spacing)
    points, masses = samples.tool_point_m, samples.masses
    fx = case.fixture
    wr = np.stack([wrench_matrix(fx.positions_m, fx.frames, m.center_of_mass_m) for m in masses])
    problems = tuple(static_problem(fx, m, case.gravity_m_per_s2) for m in masses)
    t = revolution_times(case.cutting, n_s)
    forces = _position_forces(case, t, samples)
    arms = points - np.array([m.center_of_mass_m for m in masses])
    gen = np.einsum("pij,pti->ptj", point_map(arms), forces)  # (n_pos, n_t, 6)
    spectrum = np.fft.rfft(gen, axis=1) / len(t)
    n_teeth = case.cutting.flutes
    has_runout = bool(np.any(case.cutting.runout_m != 0))
    step = 1 if has_runout else n_teeth
    idx = np.arange(0, min(n_harm * n_teeth, spectrum.shape[1] - 1) + 1, step)
    peak = int(np.argmax(np.abs(forces).max(axis=(1, 2))))
    return PassSetup(
        pass_index=pass_index,
        fronts_m=samples.path_m,
        tool_position_m=points,
        masses=masses,
        mass_matrix=np.stack([mass_matrix(m) for m in masses]),
        wrench=wr,
        problems=problems,
        time_s=t,
        force_n=forces[peak],
        generalized_force=gen,
        harmonic_index=idx,
        force_harmonics=spectrum[:, idx, :],
        spindle_omega_rad_per_s=2 * np.pi * case.cutting.spindle_speed_rpm / 60.0,
        axial_depth_m=max(e.axial_depth_m for e in samples.engagement),
        position_force_n=forces,
        frames=samples.frames,
        engagement=samples.engagement,
        static_knots=samples.static_knots,
    )


def _position_forces(case: Case, t, samples) -> np.ndarray:
    """Kinematic force on the workpiece (n_pos, n_t, 3), each distinct engagement computed once."""
    out = np.zeros((samples.n_positions, len(t), 3))
    cache: dict = {}
    for p, (eng, frame) in enumerate(zip(samples.engagement, samples.frames)):
        key = (eng.arcs_rad.tobytes(), eng.axial_depth_m, eng.feed_per_tooth_m, frame.tobytes())
        if key not in cache:
            cache[key] = position_cutting_force(case.cutting, t, frame, eng)
        out[p] = cache[key]
    return out


@dataclass(frozen=True)
class PassStatics:
    """Static contact state at every sampled position (arrays over positions)."""

    normal_force_n: np.ndarray  # (n_pos, n_c)
    tangential_force_n: np.ndarray  # (n_pos, n_c, 2)
    normal_approach_m: np.ndarray  # (n_pos, n_c)
    stiffness_n_per_m: np.ndarray  # (n_pos, n_c, 3)
    solutions: tuple  # StaticSolution objects where solved exactly (start, end, or all)

    @property
    def forces(self) -> np.ndarray:
        """(n_pos, n_c, 3) local static forces (Q_x, Q_y, P)."""
        return np.concatenate([self.tangential_force_n, self.normal_force_n[..., None]], axis=-1)

    @property
    def first(self):
        return self.solutions[0]


def static_along_pass(setup: PassSetup, clamp_forces_n, exact: bool = False) -> PassStatics:
    """Static contact forces at every sampled position.

    Along a pass only the weight changes (by the material of one stripe, under 0.1 % of it
    in the example), smoothly with the cut-front position, so by default the contact forces
    are solved exactly at the start and the end of the pass and linearly interpolated in
    between: force equilibrium stays exact (the mass is linear in the front position), the
    moment residual is second order (the removed part's centroid moves with the front);
    tests bound both against exact solves. A source whose mass changes more along a pass (a
    G-code level) gives more knots (``setup.static_knots``: every 0.05 % of mass change),
    interpolated piecewise. ``exact=True`` solves at each position."""
    fc = np.asarray(clamp_forces_n, float)
    laws = setup.problems[0].laws
    n = setup.n_positions
    knots = np.array([0, n - 1]) if setup.static_knots is None else np.asarray(setup.static_knots, int)
    if exact or n <= 2 or len(knots) >= n:
        knots = np.arange(n)
    sols, warm = [], None
    for k in knots:
        warm = solve_static(setup.problems[k], fc, warm_start=warm)
        sols.append(warm)
    kp = np.stack([x.normal_force_n for x in sols])
    kq = np.stack([x.tangential_force_n for x in sols])
    if len(knots) == n:
        p, q = kp, kq
    else:  # linear in the position along the pass between the knots
        s = setup.fronts_m
        seg = np.clip(np.searchsorted(knots, np.arange(n), side="right") - 1, 0, len(knots) - 2)
        s0, s1 = s[knots[seg]], s[knots[seg + 1]]
        w = np.where(s1 != s0, (s - s0) / np.where(s1 != s0, s1 - s0, 1.0), 0.0)[:, None]
        p = (1 - w) * kp[seg] + w * kp[seg + 1]
        q = (1 - w[..., None]) * kq[seg] + w[..., None] * kq[seg + 1]
    return PassStatics(p, q, laws.normal_approach_m(p), laws.stiffness_n_per_m(p), tuple(sols))


def static_residual(setup: PassSetup, statics: PassStatics) -> np.ndarray:
    """Equilibrium residual (n_pos, 6) of the static forces at each position."""
    require_rigid_setup(setup, "static_residual")
    x = statics.forces.reshape(setup.n_positions, -1)
    return np.einsum("pij,pj->pi", setup.wrench, x) + np.stack([pr.gravity_wrench for pr in setup.problems])


@dataclass(frozen=True)
class PassDynamics:
    """Linearised dynamics at each sampled position for one set of clamp forces."""

    static: PassStatics
    contact_stiffness_n_per_m: np.ndarray  # (n_pos, n_c, 3)
    stiffness_matrix: np.ndarray  # (n_pos, 6, 6)
    damping_matrix: np.ndarray  # (n_pos, 6, 6)
    rayleigh_alpha_per_s: float = 0.0  # C = alpha M + beta K
    rayleigh_beta_s: float = 0.0
    #: a flexible workpiece: its material's damping ratio; the checks damp each mode by the
    #: strain-energy blend (:func:`modal_damping_ratio`), ``damping_matrix`` is the Rayleigh one.
    #: None: Rayleigh on every mode (the rigid body; the FE route of ``simulate``)
    workpiece_damping_ratio: float | None = None


def pass_dynamics(case: Case, setup: PassSetup, clamp_forces_n, statics: PassStatics | None = None) -> PassDynamics:
    """M, K, C at every sampled position, K from the contact springs at the static preloads (plus,
    for a flexible workpiece, its own stiffness)."""
    statics = statics if statics is not None else static_along_pass(setup, clamp_forces_n)
    k = statics.stiffness_n_per_m
    n_pos = k.shape[0]
    kk = np.matmul(setup.wrench * k.reshape(n_pos, 1, -1), setup.wrench.transpose(0, 2, 1))
    if setup.stiffness_matrix is not None:  # a flexible workpiece: its own stiffness too
        kk = kk + setup.stiffness_matrix
    c = case.damping.alpha_per_s * setup.mass_matrix + case.damping.beta_s * kk
    return PassDynamics(statics, k, kk, c, case.damping.alpha_per_s, case.damping.beta_s,
                        case.material.damping_ratio if setup.flexible else None)


@dataclass(frozen=True)
class SteadyResponse:
    """Periodic steady response over one revolution at each sampled position."""

    time_s: np.ndarray  # (n_t,)
    displacement: np.ndarray  # (n_pos, n_t, 6) q = (u, theta) about the centre of mass
    acceleration: np.ndarray  # (n_pos, n_t, 6)
    contact_displacement_m: np.ndarray  # (n_pos, n_t, n_c, 3) d_i in the local frames
    contact_force_n: np.ndarray  # (n_pos, n_t, n_c, 3) static + dynamic (Q_x, Q_y, P)


def modal_damping_ratio(dyn: "PassDynamics", setup: PassSetup, w2: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Damping ratio of each mode (``w2`` (..., n) eigenvalues, ``phi`` (..., n_q, n) mass-normalised
    shapes) of the flexible workpiece on its contacts: the fixture's Rayleigh ratio at the
    mode's frequency and the workpiece material's ``damping_ratio``, blended by the mode's
    strain energy in the contacts and in the part, ``zeta_r = (1 - s_r) zeta_fix(w_r) + s_r
    zeta_w``, ``s_r = phi_r^T K_r phi_r / w_r^2`` (the modal strain-energy method, docs/model.md
    4.5). The rigid body's modes have ``s_r = 0``: the Rayleigh ratio of Section 4.1."""
    omega = np.sqrt(np.maximum(w2, 0.0))
    w = np.where(omega > 0, omega, 1.0)
    zeta = dyn.rayleigh_alpha_per_s / (2 * w) + dyn.rayleigh_beta_s * w / 2
    if setup.stiffness_matrix is None or dyn.workpiece_damping_ratio is None:
        return zeta
    own = np.einsum("...ir,ij,...jr->...r", phi, setup.stiffness_matrix, phi)
    share = np.clip(own / np.maximum(w2, 1e-300), 0.0, 1.0)
    return (1.0 - share) * zeta + share * dyn.workpiece_damping_ratio


def harmonic_response(setup: PassSetup, dyn: PassDynamics, quasi_static: bool = False) -> np.ndarray:
    """q_k = H(k W) G_k, (n_pos, n_h, 6) complex (docs/model.md Section 6); ``quasi_static`` drops
    inertia and damping (q = K^-1 G)."""
    omega = setup.spindle_omega_rad_per_s * setup.harmonic_index  # (n_h,)
    m, k = setup.mass_matrix, dyn.stiffness_matrix
    if quasi_static:
        return np.linalg.solve(k[:, None].astype(complex), setup.force_harmonics[..., None])[..., 0]
    # Rayleigh damping is classical: H = Phi diag(1 / (w_r^2 - w^2 + i w (alpha + beta w_r^2))) Phi^T
    # with mass-normalised modes Phi (K Phi = M Phi W^2), the same as solving
    # (K - w^2 M + i w C) q = G, at a third of the cost
    chol_inv = np.linalg.inv(np.linalg.cholesky(m))
    w2, vec = np.linalg.eigh(chol_inv @ k @ chol_inv.transpose(0, 2, 1))
    phi = chol_inv.transpose(0, 2, 1) @ vec  # (n_pos, 6, 6), columns mass-normalised
    modal_force = np.matmul(setup.force_harmonics, phi)  # (n_pos, n_h, 6)
    if setup.flexible and dyn.workpiece_damping_ratio is not None:  # strain-energy damping (docs/model.md 4.5)
        two_zeta_w = 2 * modal_damping_ratio(dyn, setup, w2, phi) * np.sqrt(np.maximum(w2, 0.0))
        den = w2[:, None, :] - (omega**2)[None, :, None] + 1j * omega[None, :, None] * two_zeta_w[:, None, :]
    else:
        den = (w2[:, None, :] - (omega**2)[None, :, None]
               + 1j * omega[None, :, None] * (dyn.rayleigh_alpha_per_s + dyn.rayleigh_beta_s * w2[:, None, :]))
    return np.matmul(modal_force / den, phi.transpose(0, 2, 1))


def synthesis_weights(setup: PassSetup) -> np.ndarray:
    """(n_h,) weights of the kept harmonics in a real signal's synthesis ``x(t) = sum_k w_k
    Re(X_k e^{i k W t})`` from one-sided coefficients ``X_k`` (rfft / n_t): 1 for the mean and
    for the Nyquist bin (``k = n_t / 2``, its own conjugate), 2 for every other; at the samples
    this is :func:`to_time` (numpy's irfft) exactly."""
    n_t = len(setup.time_s)
    idx = setup.harmonic_index
    return np.where((idx == 0) | ((n_t % 2 == 0) & (idx == n_t // 2)), 1.0, 2.0)


def to_time(setup: PassSetup, harmonics: np.ndarray, n_t: int | None = None) -> np.ndarray:
    """Real signal (n_pos, n_t, 6) over one revolution from the kept harmonics."""
    n_t = n_t or len(setup.time_s)
    full = np.zeros((harmonics.shape[0], n_t // 2 + 1, harmonics.shape[-1]), complex)
    full[:, setup.harmonic_index] = harmonics
    return np.fft.irfft(full * n_t, n=n_t, axis=1)


def steady_response(setup: PassSetup, dyn: PassDynamics, quasi_static: bool = False) -> SteadyResponse:
    """Steady periodic response: displacement, acceleration, contact displacements and forces."""
    qh = harmonic_response(setup, dyn, quasi_static)
    omega = setup.spindle_omega_rad_per_s * setup.harmonic_index
    q = to_time(setup, qh)
    acc = np.zeros_like(q) if quasi_static else to_time(setup, -(omega**2)[None, :, None] * qh)
    n_pos, n_t = q.shape[:2]
    n_c = dyn.contact_stiffness_n_per_m.shape[1]
    d = np.matmul(q, setup.wrench).reshape(n_pos, n_t, n_c, 3)
    forces = dyn.static.forces[:, None] - dyn.contact_stiffness_n_per_m[:, None] * d
    return SteadyResponse(setup.time_s, q, acc, d, forces)


# --------------------------------------------------------------------------- time domain


@dataclass(frozen=True)
class TimeDomainResult:
    time_s: np.ndarray  # (n,)
    position_index: np.ndarray  # (n,) which sampled position's dynamics was in force
    front_m: np.ndarray  # (n,) cut-front coordinate
    cutting_force_n: np.ndarray  # (n, 3) on the workpiece, workpiece frame
    displacement: np.ndarray  # (n, 6) workpiece q
    tool_displacement_m: np.ndarray  # (n, n_axes) spindle-tool, workpiece axes
    contact_displacement_m: np.ndarray  # (n, n_c, 3)
    steps_per_tooth: int


def _state_matrices(m, k, c, spindle, cut_map, frame_rot, dt):
    """Continuous state equation of workpiece (n_w coordinates: 6 rigid DOF, or modal
    coordinates of the FE model) + tool (n_a axes) driven by the force on the tool F (pass
    frame, 3): the workpiece gets -F at the cutting point. ``cut_map`` (3, n_w) is the
    cutting point's displacement (workpiece frame) per workpiece coordinate; its transpose
    maps a force there to the generalised force (collocated)."""
    n_a = len(spindle)
    n_w = m.shape[0]
    n = n_w + n_a
    mm = np.zeros((n, n))
    kk = np.zeros((n, n))
    cc = np.zeros((n, n))
    mm[:n_w, :n_w], kk[:n_w, :n_w], cc[:n_w, :n_w] = m, k, c
    for j, ax in enumerate(spindle):
        mm[n_w + j, n_w + j] = ax.mass_kg
        kk[n_w + j, n_w + j] = ax.stiffness_n_per_m
        cc[n_w + j, n_w + j] = ax.damping_n_s_per_m
    # force input: tool force F_pass (3) -> workpiece frame R^T F -> generalised
    f_wp = frame_rot.T  # (3,3) pass -> workpiece
    b_force = np.zeros((n, 3))
    b_force[:n_w] = -cut_map.T @ f_wp
    axes_index = {"x": 0, "y": 1, "z": 2}
    for j, ax in enumerate(spindle):
        b_force[n_w + j] = f_wp[axes_index[ax.axis]]
    minv = np.linalg.inv(mm)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ kk
    a[n:, n:] = -minv @ cc
    b = np.zeros((2 * n, 3))
    b[n:] = minv @ b_force
    # exact discretisation with first-order hold: expm of the augmented matrix
    big = np.zeros((2 * n + 6, 2 * n + 6))
    big[: 2 * n, : 2 * n] = a * dt
    big[: 2 * n, 2 * n: 2 * n + 3] = b * dt
    big[2 * n: 2 * n + 3, 2 * n + 3:] = np.eye(3)
    e = scipy.linalg.expm(big)
    phi = e[: 2 * n, : 2 * n]
    gamma1 = e[: 2 * n, 2 * n + 3:]
    gamma0 = e[: 2 * n, 2 * n: 2 * n + 3] - gamma1
    # relative displacement r = tool - workpiece at the cutting point, pass frame (x, y)
    rel = np.zeros((2, 2 * n))
    wp_point = frame_rot @ cut_map  # (3, n_w) pass-frame displacement of the cut point
    rel[:, :n_w] = -wp_point[:2]
    for j, ax in enumerate(spindle):
        rel[:, n_w + j] = frame_rot[:2, axes_index[ax.axis]]
    return phi, gamma0, gamma1, rel


def time_domain(case: Case, setup: PassSetup, dyn: PassDynamics, steps_per_tooth: int | None = None,
                revolutions_per_position: float | None = None, entry: bool = True,
                regenerative: bool = True, flexible=None) -> TimeDomainResult:
    """Transient simulation of the coupled workpiece + spindle–tool system.

    ``revolutions_per_position=None``: the whole pass in real time (the tool moves at the
    feed rate; the dynamics of the nearest sampled position ahead are in force).
    A number: dwell that many revolutions at each sampled position instead (the tool does
    not advance within a dwell), which is how the steady state is checked.

    ``flexible``: a :class:`clampopt.fe.response.FlexiblePassModel`; the workpiece is
    then its lowest modes (modal coordinates, no static correction), ``dyn`` is not used
    for the workpiece and ``displacement`` holds the modal coordinates."""
    require_rigid_setup(setup, "time_domain")
    if case.tool_path.source != "stripes":
        raise ValueError("simulate --time-domain follows the stripe generator's straight pass at one feed and "
                         f"engagement; this configuration's tool path is a {case.tool_path.source} program: use the "
                         "steady state (simulate without --time-domain) or the nonlinear check (--nonlinear)")
    cut = case.cutting
    n_s = steps_per_tooth or case.analysis.steps_per_tooth
    dt = cut.tooth_period_s / n_s
    frame = pass_frame(case.tool_path.pass_direction, case.tool_path.stripe_direction,
                       cut.down_milling).rotation
    if flexible is None:
        mats = [
            _state_matrices(setup.mass_matrix[p], dyn.stiffness_matrix[p], dyn.damping_matrix[p], case.spindle,
                            point_map(setup.tool_position_m[p] - setup.masses[p].center_of_mass_m), frame, dt)
            for p in range(setup.n_positions)
        ]
    else:
        w = flexible.omega_rad_per_s
        n_m = len(w)
        mats = [
            _state_matrices(np.eye(n_m), np.diag(w**2), np.diag(2 * flexible.damping_ratio * w), case.spindle,
                            flexible.cut_modal[p].T, frame, dt)
            for p in range(setup.n_positions)
        ]
    phis = np.stack([m[0] for m in mats])
    gam0 = np.stack([m[1] for m in mats])
    gam1 = np.stack([m[2] for m in mats])
    rels = np.stack([m[3] for m in mats])
    if revolutions_per_position is None:
        length = abs(setup.fronts_m[-1] - setup.fronts_m[0])
        n_steps = int(np.ceil(length / cut.feed_rate_m_per_s / dt))
        t = np.arange(n_steps + 1) * dt
        fronts = setup.fronts_m[0] + np.sign(setup.fronts_m[-1] - setup.fronts_m[0]) * cut.feed_rate_m_per_s * t
        travelled = np.abs(fronts - setup.fronts_m[0])
        seg = np.minimum(np.searchsorted(np.abs(setup.fronts_m - setup.fronts_m[0]), travelled - 1e-12),
                         setup.n_positions - 1)
    else:
        per = int(round(revolutions_per_position * cut.flutes * n_s))
        n_steps = per * setup.n_positions - 1
        t = np.arange(n_steps + 1) * dt
        seg = np.minimum(np.arange(n_steps + 1) // per, setup.n_positions - 1)
        fronts = setup.fronts_m[seg]
    ramp = int(round(cut.diameter_m / 2 / cut.feed_rate_m_per_s / dt)) if entry else 0
    ns = phis.shape[1]
    xs, f_tool = integrate_linear_pass(
        np.zeros(ns), PassMatrices(phis, gam0, gam1, rels, seg.astype(np.int64)),
        Stepping(int(n_steps), int(n_s), float(dt), 2 * np.pi * cut.spindle_speed_rpm / 60.0, int(ramp),
                 bool(regenerative)),
        tool_params(cut, setup.axial_depth_m))
    n_dof = ns // 2
    n_w = phis.shape[1] // 2 - len(case.spindle)
    q = xs[:, :n_w]
    if flexible is None:
        n_c = dyn.contact_stiffness_n_per_m.shape[1]
        d = np.einsum("tj,tjk->tk", q, setup.wrench[seg]).reshape(len(t), n_c, 3)
    else:
        d = np.einsum("ick,tk->tic", flexible.contact_modal, q)
    return TimeDomainResult(
        time_s=t, position_index=seg, front_m=fronts, cutting_force_n=-(f_tool @ frame),
        displacement=q, tool_displacement_m=xs[:, n_w:n_dof], contact_displacement_m=d, steps_per_tooth=n_s)
