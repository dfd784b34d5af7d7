"""Static clamping model: minimum total complementary energy (docs/model.md Section 3, paper
eqs. (16)-(21)).

Unknowns are the local contact forces ``x_i = (Q_xi, Q_yi, P_i)``. The problem

    minimise  Pi_c(x) = sum_i [ 3/5 kappa_i P_i^(5/3) + P_i^2 c_n,i / 2
                               + sum_j Q_ji^2 (c0_i P_i^(-1/3) + c_j,i) / 2 ]
    subject to  W x + w_g = 0            (equilibrium (17), gravity at the centre of mass)
                P_j = F_cj for clamps     (18)
                |Q_i| <= mu_i P_i         (19), which implies P_i >= 0 (20)
                P_i <= P_y,i              (21), where enforced

is convex (every term is convex in (P, Q), the friction cone is a second-order cone and the
constraints are linear), so its minimum is unique. It is solved by a primal log-barrier
interior-point method (Boyd & Vandenberghe, Convex Optimization, Alg. 11.1) with Newton
centring steps on the equality-constrained KKT system, analytic gradients and Hessians,
and block-diagonal elimination (the Hessian is 3x3 block diagonal per contact). The
duality gap bound ``theta / t`` is driven below ``1e-11`` of the energy. A strictly
feasible start comes from the frictionless equilibrium or, when that has a pulling
locator, from a linear programme (phase I), which also certifies infeasibility. The Newton
loop is the compiled kernel :func:`clampopt.kernels.statics.barrier_solve`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.optimize import linprog

from clampopt.kernels.statics import BarrierSchedule, EnergyParams, call_barrier_solve
from clampopt.model.contact import ContactLaws
from clampopt.model.fixture import Fixture, wrench_matrix
from clampopt.model.geometry import MassProperties


T_FACTOR = 50.0  # barrier weight growth per outer iteration
#: a locator whose static normal force is at most this fraction of the largest clamp force
#: (or of 1 N) carries no preload (the barrier keeps every P_i > 0 numerically)
ZERO_PRELOAD_FRACTION = 1e-6


class StaticInfeasibleError(RuntimeError):
    """No contact forces satisfy equilibrium, friction and unilaterality (and yield)."""


@dataclass(frozen=True)
class StaticProblem:
    """Everything of the static problem that does not depend on the clamp forces."""

    laws: ContactLaws
    wrench: np.ndarray  # (6, 3 n_c), moments about the centre of mass
    gravity_wrench: np.ndarray  # (6,), weight at the centre of mass
    n_locators: int
    enforce_yield: bool
    names: tuple[str, ...]
    cache: dict = field(default_factory=dict, compare=False, repr=False)  # clamp-force independent arrays
    #: a flexible workpiece (docs/model.md 3.5): its compliance between the contacts, local frames
    #: (3 n_c, 3 n_c), m/N, and the coupling of the contact forces to its weight (3 n_c,), m;
    #: None: rigid
    workpiece_compliance_m_per_n: np.ndarray | None = field(default=None, compare=False, repr=False)
    workpiece_weight_displacement_m: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def n_contacts(self) -> int:
        return self.laws.n_contacts


def static_problem(fixture: Fixture, mass: MassProperties, gravity_m_per_s2: float) -> StaticProblem:
    """The static problem of a fixture holding a workpiece with mass properties ``mass``."""
    w = wrench_matrix(fixture.positions_m, fixture.frames, mass.center_of_mass_m)
    g = np.zeros(6)
    g[2] = -mass.mass_kg * gravity_m_per_s2
    return StaticProblem(fixture.laws, w, g, fixture.n_locators, fixture.enforce_yield, fixture.names)


@dataclass(frozen=True)
class StaticSolution:
    """Contact forces and deformations of the clamped workpiece (local frames, SI).

    The forces are the solution; the quantities derived from them (approaches,
    deformations, stiffness, energy, utilisations, residual) are computed when first asked
    for (the optimiser's inner loop needs only the forces)."""

    clamp_forces_n: np.ndarray  # (n_clamps,)
    normal_force_n: np.ndarray  # (n_c,)  P_i
    tangential_force_n: np.ndarray  # (n_c, 2)  Q_xi, Q_yi
    newton_steps: int
    duality_gap_j: float
    problem: "StaticProblem" = field(repr=False, compare=False)
    central_forces: np.ndarray | None = None  # barrier point kept for warm starts

    @property
    def forces(self) -> np.ndarray:
        """(n_c, 3) local forces (Q_x, Q_y, P)."""
        return np.column_stack([self.tangential_force_n, self.normal_force_n])

    @cached_property
    def normal_approach_m(self) -> np.ndarray:
        """(n_c,) ``delta_zi`` of each contact's law at ``P_i``."""
        return self.problem.laws.normal_approach_m(self.normal_force_n)

    @cached_property
    def tangential_deformation_m(self) -> np.ndarray:
        """(n_c, 2) tangential deformation ``Q c_t(P)``."""
        return self.tangential_force_n * self.problem.laws.tangential_compliance_m_per_n(self.normal_force_n)

    @cached_property
    def stiffness_n_per_m(self) -> np.ndarray:
        """(n_c, 3) series stiffness along ``x_i, y_i, z_i`` at the preload."""
        return self.problem.laws.stiffness_n_per_m(self.normal_force_n)

    @cached_property
    def complementary_energy_j(self) -> float:
        return energy(self.problem.laws, self.forces) + workpiece_energy(self.problem, self.forces)

    @cached_property
    def yield_utilization(self) -> np.ndarray:
        """(n_c,) ``P / P_y``."""
        return self.normal_force_n / self.problem.laws.yield_force_n

    @cached_property
    def friction_utilization(self) -> np.ndarray:
        """(n_c,) ``|Q| / (mu P)`` (0 for a frictionless contact)."""
        mu = self.problem.laws.friction_coefficient
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(mu > 0, np.linalg.norm(self.tangential_force_n, axis=1) / (mu * self.normal_force_n), 0.0)

    @cached_property
    def equilibrium_residual(self) -> np.ndarray:
        """(6,) N and N m: force (3) and moment about the centre of mass (3)."""
        return self.problem.wrench @ self.forces.ravel() + self.problem.gravity_wrench


def zero_preload(sol: StaticSolution, n_locators: int) -> np.ndarray:
    """(n_c,) bool: locators without preload under clamping alone (the static state before
    a pass, gravity included), ``P_i <= ZERO_PRELOAD_FRACTION max(F_c, 1 N)``; clamps False.
    A locator without preload is held only by the cutting force's direction: it lifts off
    at the first reversal (docs/model.md Section 7)."""
    scale = max(float(np.max(sol.clamp_forces_n, initial=0.0)), 1.0)
    flag = sol.normal_force_n <= ZERO_PRELOAD_FRACTION * scale
    flag[n_locators:] = False
    return flag


# --------------------------------------------------------------------------- energy


def energy(laws: ContactLaws, x: np.ndarray) -> float:
    """Total complementary energy Pi_c of the contact springs, eq. (16) with the series springs
    of Section 2."""
    return float(np.sum(laws.complementary_energy_j(x)))


def workpiece_energy(problem: StaticProblem, x: np.ndarray) -> float:
    """A flexible workpiece's own complementary energy ``x^T C x / 2 + c^T x`` up to a constant
    (docs/model.md 3.5; 0 for the rigid one)."""
    if problem.workpiece_compliance_m_per_n is None:
        return 0.0
    xf = np.asarray(x, float).ravel()
    return float(0.5 * xf @ problem.workpiece_compliance_m_per_n @ xf + problem.workpiece_weight_displacement_m @ xf)


# --------------------------------------------------------------------------- barrier


@dataclass(frozen=True)
class _Barrier:
    mu: np.ndarray  # friction coefficients
    cone: np.ndarray  # bool: contact has a friction cone (mu > 0)
    yield_cap: np.ndarray  # P_y where enforced, inf elsewhere

    @property
    def theta(self) -> float:
        return float(2 * np.sum(self.cone) + np.sum(~self.cone) + np.sum(np.isfinite(self.yield_cap)))

    def inside(self, x) -> bool:
        p = x[:, 2]
        s = self.mu**2 * p * p - np.sum(x[:, :2] ** 2, axis=1)
        return bool(np.all(p > 0) and np.all(s[self.cone] > 0) and np.all(p < self.yield_cap))


# --------------------------------------------------------------------------- solver


def _constraints(problem: StaticProblem, clamp_forces_n: np.ndarray, frictionless: np.ndarray):
    """Equality constraints A x = b: equilibrium, clamp forces, zero friction where mu = 0.
    A is built once per problem; only the clamp rows of b change."""
    key = ("constraints", frictionless.tobytes())
    if key in problem.cache:
        a, b0, clamp_rows = problem.cache[key]
        b = b0.copy()
        b[clamp_rows] = clamp_forces_n
        return a, b
    a, b = _build_constraints(problem, clamp_forces_n, frictionless)
    problem.cache[key] = (a, b.copy(), np.arange(6, 6 + problem.n_contacts - problem.n_locators))
    return a, b


def _build_constraints(problem: StaticProblem, clamp_forces_n: np.ndarray, frictionless: np.ndarray):
    n = problem.n_contacts
    rows = [problem.wrench]
    rhs = [-problem.gravity_wrench]
    for k, j in enumerate(range(problem.n_locators, n)):
        r = np.zeros(3 * n)
        r[3 * j + 2] = 1.0
        rows.append(r[None])
        rhs.append([clamp_forces_n[k]])
    for i in np.flatnonzero(frictionless):
        r = np.zeros((2, 3 * n))
        r[0, 3 * i] = r[1, 3 * i + 1] = 1.0
        rows.append(r)
        rhs.append([0.0, 0.0])
    return np.vstack(rows), np.concatenate([np.ravel(v) for v in rhs])


def _frictionless_start(problem: StaticProblem, clamp_forces_n):
    """Least-squares locator normal forces balancing clamps and gravity with Q = 0."""
    n, nl = problem.n_contacts, problem.n_locators
    if "frictionless" not in problem.cache:
        normal_cols = problem.wrench[:, 2::3]
        problem.cache["frictionless"] = (np.linalg.pinv(normal_cols[:, :nl]), normal_cols[:, nl:])
    pinv, clamp_cols = problem.cache["frictionless"]
    p_loc = pinv @ (-problem.gravity_wrench - clamp_cols @ np.asarray(clamp_forces_n, float))
    x = np.zeros((n, 3))
    x[:nl, 2] = p_loc
    x[nl:, 2] = clamp_forces_n
    return x


def _phase_one(problem: StaticProblem, clamp_forces_n, barrier: _Barrier, n_sides: int = 16):
    """Strictly feasible start by LP, or raise :class:`StaticInfeasibleError`.

    Inner polygon of each friction cone with ``n_sides`` faces: maximise the margin ``s`` of
    every inequality. If the best margin is not positive, the outer polygon decides: if even
    it is infeasible, no force distribution exists."""
    n, nl = problem.n_contacts, problem.n_locators
    a_eq, b_eq = _constraints(problem, clamp_forces_n, ~barrier.cone)
    ang = 2 * np.pi * np.arange(n_sides) / n_sides
    scale = max(float(np.max(np.abs(b_eq))), 1.0)

    def build(shrink: float, with_margin: bool):
        rows, rhs = [], []
        for i in range(n):
            base = 3 * i
            if barrier.cone[i]:
                for a in ang:
                    r = np.zeros(3 * n + 1)
                    r[base], r[base + 1], r[base + 2] = np.cos(a), np.sin(a), -barrier.mu[i] * shrink
                    r[-1] = scale * 1e-3 if with_margin else 0.0
                    rows.append(r)
                    rhs.append(0.0)
            r = np.zeros(3 * n + 1)
            r[base + 2] = -1.0
            r[-1] = scale * 1e-3 if with_margin else 0.0
            rows.append(r)
            rhs.append(0.0)
            if np.isfinite(barrier.yield_cap[i]):
                r = np.zeros(3 * n + 1)
                r[base + 2] = 1.0
                r[-1] = scale * 1e-3 if with_margin else 0.0
                rows.append(r)
                rhs.append(barrier.yield_cap[i])
        a_ub = np.array(rows)
        a_eq1 = np.hstack([a_eq, np.zeros((a_eq.shape[0], 1))])
        cost = np.zeros(3 * n + 1)
        cost[-1] = -1.0
        bounds = [(None, None)] * (3 * n) + ([(None, 1.0)] if with_margin else [(0.0, 0.0)])
        return linprog(cost, A_ub=a_ub, b_ub=rhs, A_eq=a_eq1, b_eq=b_eq, bounds=bounds, method="highs")

    res = build(np.cos(np.pi / n_sides), True)
    if res.status == 0 and res.x[-1] > 1e-9:
        return res.x[:-1].reshape(n, 3)
    outer = build(1.0, False)
    clamp_text = ", ".join(f"{name} = {f:.6g} N" for name, f in zip(problem.names[nl:], clamp_forces_n))
    yield_text = " and every contact below its yield force (enforced)" if np.any(np.isfinite(barrier.yield_cap)) else ""
    if outer.status == 2 or (res.status == 0 and res.x[-1] <= 1e-9 and outer.status != 0):
        raise StaticInfeasibleError(
            "the clamps cannot hold the workpiece statically: no set of contact forces with every "
            "locator pushing (P >= 0), every tangential force inside its friction cone"
            f"{yield_text} balances the clamp forces ({clamp_text}) and gravity")
    raise StaticInfeasibleError(
        "the clamps hold the workpiece only on the boundary of the friction cones or of the "
        f"yield limit (no strictly feasible contact forces) at {clamp_text}")


def solve_static(
    problem: StaticProblem,
    clamp_forces_n,
    warm_start: StaticSolution | None = None,
    rel_gap: float = 1e-11,
    max_newton: int = 500,
    initial_forces: np.ndarray | None = None,
) -> StaticSolution:
    """Minimum complementary energy contact forces for given clamp forces.

    The start point is the frictionless load path when it is strictly feasible; otherwise
    ``warm_start`` (a solution for other clamp forces of the same problem), whose point on
    the central path is shifted to the new clamp forces along the frictionless load path;
    otherwise a phase-I linear programme. The barrier weight always starts low: restarting
    it high from a previous solution was measured to cost more Newton steps than it saves
    (the central path hugs the friction-cone boundary). Raises
    :class:`StaticInfeasibleError` when no admissible force distribution exists."""
    laws = problem.laws
    fc = np.asarray(clamp_forces_n, float).ravel()
    n, nl = problem.n_contacts, problem.n_locators
    if fc.shape[0] != n - nl:
        raise ValueError(f"expected {n - nl} clamp forces, got {fc.shape[0]}")
    cone = laws.friction_coefficient > 0
    cap = np.where(problem.enforce_yield, laws.yield_force_n, np.inf) * np.ones(n)
    if problem.enforce_yield and np.any(fc >= cap[nl:]):
        bad = [f"{problem.names[nl + k]} = {fc[k]:.6g} N > P_y = {cap[nl + k]:.4g} N"
               for k in range(n - nl) if fc[k] >= cap[nl + k]]
        raise StaticInfeasibleError("contact yield (21) is enforced and a clamp force exceeds its yield force: "
                                    + ", ".join(bad))
    cap[nl:] = np.inf  # clamp normal forces are fixed; their yield is checked above
    barrier = _Barrier(laws.friction_coefficient, cone, cap)
    a, b = _constraints(problem, fc, ~cone)
    theta = barrier.theta
    warm_ratio = 1e-3

    base = _frictionless_start(problem, fc)
    x = None
    if initial_forces is not None:
        x = np.array(initial_forces, float).reshape(n, 3)
        if not barrier.inside(x) or np.abs(a @ x.ravel() - b).max() > 1e-9 * max(np.abs(b).max(), 1.0):
            raise ValueError("initial_forces must satisfy equilibrium and lie strictly inside the friction cones")
    elif barrier.inside(base) and np.abs(a @ base.ravel() - b).max() <= 1e-9 * max(np.abs(b).max(), 1.0):
        x = base  # the frictionless load path is strictly feasible: no phase I needed
    elif warm_start is not None and warm_start.central_forces is not None:
        # shift a previous central point to the new clamp forces along the frictionless
        # load path (keeps equilibrium exact); used when it stays strictly feasible
        cand = warm_start.central_forces + base - _frictionless_start(problem, warm_start.clamp_forces_n)
        if barrier.inside(cand):
            x = cand
    if x is None:
        x = _phase_one(problem, fc, barrier)
    e0 = max(energy(laws, x), 1e-30)
    t, t_final = theta / e0, theta / (rel_gap * e0)
    c1 = laws.tangential_linear_compliance_m_per_n
    params = EnergyParams(laws.normal_power_compliance, laws.normal_linear_compliance_m_per_n,
                          laws.tangential_power_compliance,
                          np.ascontiguousarray(c1[:, 0]), np.ascontiguousarray(c1[:, 1]),
                          laws.friction_coefficient**2, cone, cap, *_flexible_terms(problem))
    x, steps, t, central, status = call_barrier_solve(
        x, a, b, params, BarrierSchedule(t, t_final, warm_ratio, T_FACTOR, max_newton))
    if status != 0:  # a second start: the phase-I point, with more Newton steps
        x1 = _phase_one(problem, fc, barrier)
        t1 = theta / max(energy(laws, x1), 1e-30)
        x, steps2, t, central, status = call_barrier_solve(
            x1, a, b, params, BarrierSchedule(t1, t_final, warm_ratio, T_FACTOR, 4 * max_newton))
        steps += steps2
    if status != 0:
        raise RuntimeError("static solve did not converge (Newton step limit); please report this case")
    return _solution(problem, fc, x, steps, theta / t, central)


def _flexible_terms(problem: StaticProblem) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's ``flex``, ``flex_lin`` (empty for a rigid workpiece)."""
    if problem.workpiece_compliance_m_per_n is None:
        return np.zeros((0, 0)), np.zeros(0)
    return (np.ascontiguousarray(problem.workpiece_compliance_m_per_n, float),
            np.ascontiguousarray(problem.workpiece_weight_displacement_m, float))


def _solution(problem: StaticProblem, fc, x, steps, gap, central=None) -> StaticSolution:
    return StaticSolution(clamp_forces_n=fc.copy(), normal_force_n=x[:, 2].copy(), tangential_force_n=x[:, :2].copy(),
                          newton_steps=steps, duality_gap_j=gap, problem=problem, central_forces=central)