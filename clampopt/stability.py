"""Fixturing stability checks over a pass (MODEL.md Section 7, paper eqs. (23)-(25)).

1. Lift-off (23a) on the compatible linear response: ``Delta_z(t) = d_z(t) - delta_z <= 0``.
2. Local slip (23b), force form: ``P(t)`` from the nonlinear Hertz-in-series law at the total
   approach ``delta_z - d_z(t)``, ``Q(t) = Q - k_t d_t(t)``; holds when ``|Q(t)| <= mu P(t)``.
3. Restraint: at every instant some contact forces (locators ``P >= P_min``, tangential
   forces in their friction cones, clamps at their clamp force) balance gravity, the cutting
   force and the inertial load ``-M q''``; margin ``lambda``, the largest factor on the
   machining load (cutting + inertia) that can still be balanced (holds when ``>= 1``).

The restraint check is a linear programme per instant in its plain form (friction cones as
inscribed polygons). Here it is evaluated in closed form: the loads the fixture can balance
form the convex polyhedron ``C(F) = sum_j F_j Z_j + cone(locator friction cones)``, whose facet
normals do not depend on the clamp forces (the normal fan of a Minkowski sum does not change
when its positive summands are scaled) and whose facet offsets are linear in them. The facets
are found once per fixture (convex hull of the homogenised generators), after which
``lambda(t)`` at every instant is a matrix product and a minimum. ``tests/`` check it against
``scipy.optimize.linprog`` on random loads.

:class:`PassEvaluator` is the one evaluation function ``clamp forces -> margins`` that the
optimiser calls: everything that does not depend on the clamp forces is computed once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.spatial import ConvexHull

from .config import Study
from .fixture import Fixture, wrench_matrix
from .simulate import PassSetup, harmonic_response, pass_dynamics, pass_setup, static_along_pass
from .statics import StaticInfeasibleError

CRITERIA = ("default", "paper")


# --------------------------------------------------------------------------- restraint set


def friction_polygon(n_sides: int) -> np.ndarray:
    """Unit directions (n_sides, 2) of the polygon inscribed in the friction circle."""
    th = 2 * np.pi * np.arange(n_sides) / n_sides
    return np.column_stack([np.cos(th), np.sin(th)])


def contact_generators(fixture: Fixture, n_sides: int, length_scale_m: float) -> np.ndarray:
    """Wrenches (about the origin, moments / length scale) of the friction-cone edge forces
    ``n_i + mu (cos t1 + sin t2)`` of every contact, shape (n_c, n_sides, 6)."""
    w = wrench_matrix(fixture.positions_m, fixture.frames, np.zeros(3))
    w[3:] /= length_scale_m
    poly = friction_polygon(n_sides)
    out = np.empty((fixture.n_contacts, n_sides, 6))
    for i in range(fixture.n_contacts):
        mu = fixture.laws.friction_coefficient[i]
        local = np.column_stack([mu * poly, np.ones(n_sides)])  # (n_sides, 3) (Q_x, Q_y, P)
        out[i] = local @ w[:, 3 * i: 3 * i + 3].T
    return out


@dataclass(frozen=True)
class RestraintSet:
    """Facets ``y_r . w <= sum_j F_j clamp_support[r, j] + P_min locator_support[r]`` of the
    set of (scaled) wrenches the fixture can exert on the workpiece."""

    normals: np.ndarray  # (n_f, 6)
    clamp_support: np.ndarray  # (n_f, n_clamps)
    locator_support: np.ndarray  # (n_f,)
    length_scale_m: float
    n_sides: int

    def offsets(self, clamp_forces_n, min_locator_force_n: float = 0.0) -> np.ndarray:
        return self.clamp_support @ np.asarray(clamp_forces_n, float) + min_locator_force_n * self.locator_support

    def scale(self, wrench) -> np.ndarray:
        """Wrench (..., 6) in N, N m about the origin -> the scaled coordinates of the set."""
        w = np.array(wrench, float)
        w[..., 3:] /= self.length_scale_m
        return w


def restraint_set(fixture: Fixture, n_sides: int = 8, length_scale_m: float = 0.15) -> RestraintSet:
    """Facet normals of ``C(F)`` from the convex hull of the homogenised generators
    ``(v, 1)`` (clamp polygon sums, unit clamp forces) and ``(g, 0)`` (locator cone edges).

    Locators with ``P >= P_min`` are represented conservatively as ``P_min n_i`` plus the
    friction cone (a subset of the exact set)."""
    gen = contact_generators(fixture, n_sides, length_scale_m)
    nl = fixture.n_locators
    rays = gen[:nl].reshape(-1, 6)
    clamp_polys = gen[nl:]
    verts = np.zeros((1, 6))
    for poly in clamp_polys:  # Minkowski sum of the clamp polygons (unit clamp forces)
        verts = (verts[:, None, :] + poly[None, :, :]).reshape(-1, 6)
    pts = np.vstack([np.hstack([verts, np.ones((len(verts), 1))]),
                     np.hstack([rays, np.zeros((len(rays), 1))]), np.zeros((1, 7))])
    hull = ConvexHull(pts, qhull_options="Qx")
    eq = hull.equations  # a . x + b <= 0 inside
    through = np.abs(eq[:, -1]) < 1e-9 * np.abs(eq[:, :-1]).max()
    a = eq[through, :-1]  # (., 7): y . w + y_h * h <= 0 for (w, h) in the cone
    y = a[:, :6]
    keep = np.linalg.norm(y, axis=1) > 1e-9  # drop the facet at infinity
    a, y = a[keep], y[keep]
    y_n = np.linalg.norm(y, axis=1, keepdims=True)
    a, y = a / y_n, y / y_n
    a = np.unique(np.round(a, 10), axis=0)
    y = a[:, :6]
    # support of each clamp polygon and the locator normal wrenches along each facet normal
    clamp_support = np.stack([np.max(poly @ y.T, axis=0) for poly in clamp_polys], axis=1)
    w0 = wrench_matrix(fixture.positions_m, fixture.frames, np.zeros(3))
    w0[3:] /= length_scale_m
    loc_normals = np.stack([w0[:, 3 * i + 2] for i in range(nl)])  # (nl, 6)
    locator_support = (y @ loc_normals.T).sum(axis=1)
    return RestraintSet(y, clamp_support, locator_support, length_scale_m, n_sides)


@njit(cache=True)
def _bounded_min_ratio(bound, slack, y, m, tiny):
    """min_r slack[r, g] / max_t(-y_r . m[g, t]) per group g, visiting facets in increasing
    order of their lower bound ``bound[r, g]`` and stopping once the bound reaches the best
    value found (exact branch and bound)."""
    n_f, n_g = bound.shape
    n_t = m.shape[1]
    out = np.full(n_g, np.inf)
    for g in range(n_g):
        order = np.argsort(bound[:, g])
        best = np.inf
        for idx in range(n_f):
            r = order[idx]
            if bound[r, g] >= best:
                break
            push = -np.inf
            for t in range(n_t):
                v = 0.0
                for j in range(6):
                    v -= y[r, j] * m[g, t, j]
                if v > push:
                    push = v
            if push > tiny:
                ratio = slack[r, g] / push
                if ratio < best:
                    best = ratio
        out[g] = best
    return out


def load_factor(rset: RestraintSet, clamp_forces_n, gravity_wrench, machining_wrench,
                min_locator_force_n: float = 0.0, harmonics=None, n_exact_harmonics: int = 4) -> np.ndarray:
    """Largest ``lambda`` with ``-(w_g + lambda w_m(t)) in C(F)`` at every instant ``t`` of
    each group.

    ``gravity_wrench`` (n_g, 6) and ``machining_wrench`` (n_g, n_t, 6): loads on the
    workpiece about the origin (N, N m), ``n_g`` groups (tool positions) of ``n_t`` instants
    sharing one weight. Returns (n_g,) the minimum over each group's instants: per facet
    ``r``, ``lambda_r = (h_r + y_r . w_g) / max_t(-y_r . w_m(t))``; ``inf`` when no facet
    limits the machining load, ``-inf`` when even the weight alone cannot be balanced.

    Exact branch and bound: an upper bound of ``max_t`` gives a lower bound of ``lambda_r``;
    facets are evaluated exactly in increasing order of their bound until the bound reaches
    the best value found. The bound is a ball around each group's
    loads or, given the load's Fourier coefficients ``harmonics`` (n_g, n_h, 6; index 0 the
    mean, ``w(t) = c_0 + 2 Re sum c_k e^(i k w t)``), the triangle inequality
    ``max_t(-y . w) <= -y . c_0 + 2 sum_k |y . c_k|`` on the first ``n_exact_harmonics``
    and ``2 |c_k|`` on the rest."""
    h = rset.offsets(clamp_forces_n, min_locator_force_n)  # (n_f,)
    g = rset.scale(gravity_wrench).reshape(-1, 6)
    m = rset.scale(machining_wrench)
    n_g = m.shape[0]
    y = rset.normals
    slack = h[:, None] + y @ g.T  # (n_f, n_g)
    if np.any(slack < -1e-9 * max(float(np.abs(h).max()), 1.0)):
        bad = slack.min(axis=0) < -1e-9 * max(float(np.abs(h).max()), 1.0)
    else:
        bad = np.zeros(n_g, bool)
    slack = np.maximum(slack, 0.0)
    if harmonics is None:
        centre = m.mean(axis=1)  # (n_g, 6)
        radius = np.linalg.norm(m - centre[:, None, :], axis=2).max(axis=1)  # (n_g,)
        upper = -(y @ centre.T) + radius[None, :]  # >= max_t(-y . w_m)
    else:
        c = rset.scale(harmonics.real) + 1j * rset.scale(harmonics.imag)  # (n_g, n_h, 6)
        kx = min(n_exact_harmonics + 1, c.shape[1])
        head = c[:, 1:kx]  # (n_g, kx-1, 6)
        proj = np.abs(np.tensordot(y, head.real, axes=([1], [2])) + 1j * np.tensordot(y, head.imag, axes=([1], [2])))
        tail = 2.0 * np.linalg.norm(c[:, kx:], axis=2).sum(axis=1)  # (n_g,)
        upper = -(y @ c[:, 0].real.T) + 2.0 * proj.sum(axis=2) + tail[None, :]
    tiny = 1e-12 * max(float(np.abs(m).max(initial=0.0)), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(upper > tiny, slack / upper, np.inf)  # <= lambda_r
    best = _bounded_min_ratio(np.ascontiguousarray(bound), np.ascontiguousarray(slack), np.ascontiguousarray(y),
                              np.ascontiguousarray(m), tiny)
    return np.where(bad, -np.inf, best)


_RESTRAINT_SETS: dict = {}  # (id(fixture), n_sides) -> (fixture, set); the fixture is kept so its id stays unique


def fixture_restraint_set(fixture: Fixture, n_sides: int) -> RestraintSet:
    """:func:`restraint_set`, computed once per fixture object and polygon size (the facets
    depend only on the layout, friction and polygon, not on the pass or the clamp forces)."""
    key = (id(fixture), n_sides)
    if key not in _RESTRAINT_SETS:
        if len(_RESTRAINT_SETS) >= 8:
            _RESTRAINT_SETS.clear()
        _RESTRAINT_SETS[key] = (fixture, restraint_set(fixture, n_sides))
    return _RESTRAINT_SETS[key][1]


# --------------------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class Margins:
    """Every check at every contact over a pass, for one set of clamp forces."""

    clamp_forces_n: np.ndarray
    criterion: str
    liftoff_m: np.ndarray  # (n_c,) max_t Delta_z; <= 0 holds
    liftoff_ratio: np.ndarray  # (n_c,) max_t d_z / delta_z; < 1 holds
    slip_n: np.ndarray  # (n_c,) max_t |Q(t)| - mu P(t); <= 0 holds
    slip_ratio: np.ndarray  # (n_c,) max_t |Q(t)| / (mu P(t)); < 1 holds
    worst_position_index: np.ndarray  # (n_c,) position of the deciding local check's maximum
    restraint_load_factor: float  # min_t lambda; >= 1 holds
    restraint_position_index: int
    restraint_along_pass: np.ndarray  # (n_pos,) min over each position's instants
    static_lifted: np.ndarray  # (n_c,) bool: no preload under clamping alone
    yield_utilization: np.ndarray  # (n_c,) P / P_y, max over the pass (static)
    min_normal_force_n: np.ndarray  # (n_c,) min_t P(t), nonlinear normal law
    stable: bool
    limiting_check: str  # 'lift-off', 'slip', 'restraint', 'static lift-off', 'static'
    limiting_contact: str  # contact name, or 'restraint'
    violation: float  # sum of positive excess utilisations of the deciding checks
    utilization: float  # largest deciding utilisation (1 = on the limit)
    names: tuple = field(default=(), repr=False)
    chatter_spectral_radius: float = float("nan")  # max over the checked positions; nan: not checked
    chatter_stable: bool | None = None  # None: not checked (the optimiser's inner loop)


def _restraint_instants(setup: PassSetup, acc, instants):
    """Machining wrench about the origin (n_pos, n_i, 6): cutting force at the cutting point
    plus the inertial load -M q'' (at the centre of mass)."""
    com = np.array([m.center_of_mass_m for m in setup.masses])  # (n_pos, 3)
    gen = setup.generalized_force[:, instants]  # about the CoM
    inertial = -np.einsum("pij,ptj->pti", setup.mass_matrix, acc)
    w = gen + inertial
    force = w[..., :3]
    moment = w[..., 3:] + np.cross(com[:, None, :], force)
    return np.concatenate([force, moment], axis=-1)


class PassEvaluator:
    """``clamp forces -> Margins`` for one pass; clamp-force independent work done once."""

    def __init__(self, study: Study, pass_index: int, criterion: str | None = None, quasi_static: bool = False,
                 setup: PassSetup | None = None):
        self.study = study
        self.pass_index = pass_index
        self.criterion = criterion or study.spec.analysis.criterion
        if self.criterion not in CRITERIA:
            raise ValueError(f"criterion {self.criterion!r}: use one of {CRITERIA}")
        self.quasi_static = quasi_static
        self.setup = setup or pass_setup(study, pass_index)
        s = self.setup
        fx = study.fixture
        n_t = len(s.time_s)
        periodic = s.harmonic_index.size > 1 and np.all(s.harmonic_index % study.cutting.flutes == 0)
        n_eval = n_t // study.cutting.flutes if periodic else n_t
        self.instants = np.arange(n_eval)  # one tooth period suffices when tooth-periodic
        omega = s.spindle_omega_rad_per_s * s.harmonic_index
        t = s.time_s[self.instants]
        basis = np.exp(1j * np.outer(t, omega)) * np.where(s.harmonic_index == 0, 1.0, 2.0)  # (n_i, n_h)
        # real form: Re(B c) = B_r Re(c) - B_i Im(c); acceleration basis carries -w^2
        self._basis = np.hstack([basis.real, -basis.imag])  # (n_i, 2 n_h)
        self._basis_acc = self._basis * np.concatenate([-(omega**2), -(omega**2)])[None, :]
        self._omega2 = omega**2
        self.restraint = fixture_restraint_set(fx, study.spec.analysis.friction_facets)
        com = np.array([m.center_of_mass_m for m in s.masses])
        g = np.stack([pr.gravity_wrench for pr in s.problems])  # about the CoM: pure force
        self._gravity = np.concatenate([g[:, :3], np.cross(com, g[:, :3])], axis=1)[:, None, :]  # (n_pos,1,6)
        self._cut_origin = _restraint_instants(s, np.zeros((s.n_positions, len(self.instants), 6)), self.instants)
        self._mass_t = s.mass_matrix.transpose(0, 2, 1)
        # wrench about the CoM -> about the origin: [F ; M + r_G x F] (row-vector form)
        to_origin = np.tile(np.eye(6), (s.n_positions, 1, 1))
        from .simulate import skew

        to_origin[:, :3, 3:] = skew(com).transpose(0, 2, 1)
        self._to_origin = to_origin
        self.evaluations = 0

    def _time(self, harm, basis):
        """Re(sum_k c_k e^{i w_k t}) at the evaluation instants, (n_pos, n_i, 6)."""
        return np.matmul(basis, np.concatenate([harm.real, harm.imag], axis=1))

    def __call__(self, clamp_forces_n, all_checks: bool = True) -> Margins:
        self.evaluations += 1
        study, s = self.study, self.setup
        fx = study.fixture
        laws = fx.laws
        fc = np.asarray(clamp_forces_n, float)
        names = fx.names
        statics = static_along_pass(s, fc)
        dyn = pass_dynamics(study, s, fc, statics)
        qh = harmonic_response(s, dyn, self.quasi_static)
        q = self._time(qh, self._basis)
        acc = np.zeros_like(q) if self.quasi_static else self._time(qh, self._basis_acc)
        n_pos, n_i = q.shape[:2]
        n_c = fx.n_contacts
        d = np.matmul(q, s.wrench).reshape(n_pos, n_i, n_c, 3)
        delta = statics.normal_approach_m  # (n_pos, n_c)
        dz = d[..., 2]
        lift = dz - delta[:, None, :]
        liftoff_m = lift.max(axis=(0, 1))
        with np.errstate(divide="ignore", invalid="ignore"):
            lift_ratio_pos = np.where(delta[:, None, :] > 0, dz / delta[:, None, :], np.inf).max(axis=1)
        liftoff_ratio = lift_ratio_pos.max(axis=0)
        need_slip = all_checks or self.criterion == "paper"
        if need_slip:
            p_t = laws.normal_force_n(delta[:, None, :] - dz)
            q_t = statics.tangential_force_n[:, None] - statics.stiffness_n_per_m[:, None, :, :2] * d[..., :2]
            qn = np.linalg.norm(q_t, axis=-1)
            mu_p = laws.friction_coefficient * p_t
            slip_n = (qn - mu_p).max(axis=(0, 1))
            with np.errstate(divide="ignore", invalid="ignore"):
                slip_ratio_pos = np.where(mu_p > 0, qn / mu_p, np.where(qn > 0, np.inf, 0.0)).max(axis=1)
            slip_ratio = slip_ratio_pos.max(axis=0)
            min_p = p_t.min(axis=(0, 1))
        else:
            slip_n = slip_ratio = min_p = np.full(n_c, np.nan)
            slip_ratio_pos = np.zeros((n_pos, n_c))
        need_restraint = all_checks or self.criterion == "default"
        if need_restraint:
            inertial = -np.matmul(acc, self._mass_t)  # -M q'' about the CoM
            w_m = self._cut_origin + np.matmul(inertial, self._to_origin)
            # Fourier coefficients of the machining load (about the origin) for the bound
            w_h = s.force_harmonics + self._omega2[None, :, None] * np.matmul(qh, self._mass_t)
            w_h = np.matmul(w_h, self._to_origin)
            lam_pos = load_factor(self.restraint, fc, self._gravity[:, 0], w_m, fx.min_locator_force_n,
                                  harmonics=w_h)
            r_idx = int(np.argmin(lam_pos))
            lam_min = float(lam_pos[r_idx])
        else:
            lam_pos = np.full(n_pos, np.nan)
            r_idx, lam_min = 0, np.nan
        static_lifted = statics.normal_force_n.min(axis=0) <= 1e-6 * max(fc.max(), 1.0)
        yield_u = (statics.normal_force_n / laws.yield_force_n).max(axis=0)
        # verdict
        if self.criterion == "default":
            local_pos = lift_ratio_pos
            local_u = liftoff_ratio
            local_name = "lift-off"
        else:
            local_pos = np.maximum(lift_ratio_pos, slip_ratio_pos)
            local_u = np.maximum(liftoff_ratio, slip_ratio)
            local_name = None
        worst_pos = np.argmax(local_pos, axis=0)
        excess = np.maximum(local_u - 1.0, 0.0)
        violation = float(np.sum(np.where(np.isfinite(excess), excess, 1e6)))
        utilization = float(np.max(local_u))
        check, contact = None, names[int(np.argmax(local_u))]
        if local_name is None:
            i = int(np.argmax(local_u))
            check = "slip" if slip_ratio[i] > liftoff_ratio[i] else "lift-off"
        else:
            check = local_name
        if self.criterion == "default":
            r_u = 1.0 / lam_min if lam_min > 0 else np.inf
            violation += (min(r_u - 1.0, 1e6) if r_u > 1.0 else 0.0)
            if r_u >= utilization:
                utilization, check, contact = r_u, "restraint", "restraint"
        if np.any(static_lifted):
            violation += 1e6
            i = int(np.argmax(static_lifted))
            check, contact, utilization = "static lift-off", names[i], np.inf
        chatter_rho, chatter_ok = float("nan"), None
        if all_checks and not self.quasi_static:
            from .chatter import pass_chatter

            ch = pass_chatter(study, s, dyn)
            chatter_rho, chatter_ok = ch.max_spectral_radius, ch.stable
            if not chatter_ok:  # the forced-vibration analysis does not hold: its own reason
                violation += 1e3 + (chatter_rho - 1.0)
                check, contact, utilization = "chatter", "cutter-workpiece", max(utilization, chatter_rho)
        stable = violation == 0.0 and utilization <= 1.0 and np.all(liftoff_m <= 0)
        return Margins(
            clamp_forces_n=fc, criterion=self.criterion, liftoff_m=liftoff_m, liftoff_ratio=liftoff_ratio,
            slip_n=slip_n, slip_ratio=slip_ratio, worst_position_index=worst_pos,
            restraint_load_factor=lam_min, restraint_position_index=r_idx, restraint_along_pass=lam_pos,
            static_lifted=static_lifted, yield_utilization=yield_u, min_normal_force_n=min_p, stable=bool(stable),
            limiting_check=check, limiting_contact=contact, violation=violation, utilization=utilization,
            names=names, chatter_spectral_radius=chatter_rho, chatter_stable=chatter_ok)

    def batch(self, clamp_forces_n, all_checks: bool = False) -> list[Margins]:
        """Evaluate several candidates (rows); infeasible statics give an unstable margin."""
        out = []
        for f in np.atleast_2d(clamp_forces_n):
            try:
                out.append(self(f, all_checks=all_checks))
            except StaticInfeasibleError:
                out.append(infeasible_margins(self.study, f, self.criterion))
        return out


def infeasible_margins(study: Study, clamp_forces_n, criterion: str) -> Margins:
    """Margins of clamp forces for which no static equilibrium exists."""
    n = study.fixture.n_contacts
    nan = np.full(n, np.nan)
    return Margins(np.asarray(clamp_forces_n, float), criterion, nan, nan, nan, nan, np.zeros(n, int), -np.inf, 0,
                   np.array([-np.inf]), np.ones(n, bool), nan, nan, False, "static", "static equilibrium",
                   1e9, np.inf, study.fixture.names)
