"""Fixturing stability checks over a pass (docs/model.md Section 7, paper eqs. (23)-(25)).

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
optimiser calls: everything that does not depend on the clamp forces is computed once. It
computes the checks its criterion needs (:mod:`clampopt.checks.criteria`; all of them with
``all_checks``) and leaves the verdict, and the ranking of candidates, to the criterion.
Chatter decides under every criterion (:mod:`clampopt.checks.chatter.deciding`): in the inner
loop it is evaluated last, only for a candidate that every other deciding check holds, at the
active positions (proved by the norm bound where it can); with ``all_checks`` at every
position that cuts, by the eigenvalues.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from clampopt.checks.criteria import Checks, Criterion, get_criterion
from clampopt.checks.restraint import fixture_restraint_set, load_factor
from clampopt.model.case import Case
from clampopt.model.response import (PassSetup, PassStatics, harmonic_response, pass_dynamics, skew, static_along_pass,
                                     synthesis_weights)
from clampopt.model.statics import StaticInfeasibleError
from clampopt.model.workpiece_models import decision_setup


# --------------------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class Margins:
    """Every check at every contact over a pass, for one set of clamp forces."""

    clamp_forces_n: np.ndarray
    criterion: str  # registered name (clampopt.registry.CRITERIA)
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
    limiting_check: str  # 'lift-off', 'slip', 'restraint', 'static lift-off', 'chatter', 'static'
    limiting_contact: str  # contact name, 'restraint', 'cutter-workpiece' or 'static equilibrium'
    violation: float  # sum of the excess utilisations of the deciding checks (inf: one unbounded)
    utilization: float  # largest deciding utilisation (1 = on the limit)
    names: tuple = field(default=(), repr=False)
    chatter_spectral_radius: float = float("nan")  # max over the checked positions; nan: not checked
    chatter_stable: bool | None = None  # None: not checked (the optimiser's inner loop)
    statically_feasible: bool = True  # False: no static equilibrium (nothing else computed)
    yield_enforced: bool = False  # contact_yield: enforce: P / P_y <= 1 decides with the criterion
    liftoff_ratio_along_pass: np.ndarray | None = field(default=None, repr=False)  # (n_pos, n_c) max d_z/delta_z
    slip_ratio_along_pass: np.ndarray | None = field(default=None, repr=False)  # (n_pos, n_c) max |Q|/(mu P)
    chatter_decides: bool = True  # analysis.chatter: decide
    chatter: object | None = field(default=None, repr=False)  # ChatterVerdict (positions, spectral radii)


def _restraint_instants(setup: PassSetup, acc, instants):
    """Machining wrench about the origin (n_pos, n_i, 6): cutting force at the cutting point
    plus the inertial load -M q'' (at the centre of mass)."""
    com = np.array([m.center_of_mass_m for m in setup.masses])  # (n_pos, 3)
    gen = setup.rigid_wrench(setup.generalized_force[:, instants])  # about the CoM
    inertial = -np.einsum("pij,ptj->pti", setup.rigid_mass(), acc)
    w = gen + inertial
    force = w[..., :3]
    moment = w[..., 3:] + np.cross(com[:, None, :], force)
    return np.concatenate([force, moment], axis=-1)


@dataclass(frozen=True)
class _Response:
    """The linear response of one candidate at the evaluation instants."""

    statics: PassStatics
    dyn: object  # PassDynamics
    harmonics: np.ndarray  # (n_pos, n_h, 6) complex
    acceleration: np.ndarray  # (n_pos, n_i, 6)
    contact_displacement_m: np.ndarray  # (n_pos, n_i, n_c, 3) local frames


@dataclass(frozen=True)
class _LiftOff:
    liftoff_m: np.ndarray  # (n_c,)
    ratio: np.ndarray  # (n_c,)
    ratio_along_pass: np.ndarray  # (n_pos, n_c)


@dataclass(frozen=True)
class _Slip:
    slip_n: np.ndarray  # (n_c,)
    ratio: np.ndarray  # (n_c,)
    ratio_along_pass: np.ndarray  # (n_pos, n_c)
    min_normal_force_n: np.ndarray  # (n_c,)


class PassEvaluator:
    """``clamp forces -> Margins`` for one pass; clamp-force independent work done once.

    ``criterion``: a registered name, an alias or a :class:`~clampopt.checks.criteria.Criterion`
    (default: the case's ``analysis.criterion``). ``evaluator.criterion`` is its registered
    name, ``evaluator.rule`` the criterion object.

    Chatter is a lazy constraint of the search (:func:`clampopt.study.optimize.with_chatter_rounds`):
    while ``chatter_in_search`` is False the inner loop (``all_checks`` False) leaves it out,
    and the full evaluation of the answer decides by it. A minimum of the problem without the
    chatter constraint that is chatter-free is the minimum with it (the constraint only removes
    candidates); only when the answer chatters does the search run again with chatter in the
    inner loop. ``screen``: the certified search's screen, whose optimum is only a starting
    direction (the certified search decides chatter itself): never escalated."""

    def __init__(self, case: Case, pass_index: int, criterion: "str | Criterion | None" = None,
                 quasi_static: bool = False, setup: PassSetup | None = None, screen: bool = False):
        self.case = case
        self.pass_index = pass_index
        rule = get_criterion(criterion or case.analysis.criterion)
        if rule.certified:  # decided by the nonlinear check: the evaluator computes its fast screen
            rule = get_criterion(rule.screen)
        self.rule = rule
        self.criterion = self.rule.name
        self.quasi_static = quasi_static
        # contact_yield: enforce is a constraint of the criterion (P / P_y <= 1, ranked by its
        # excess), not of the statics: the evaluator solves the compatible statics uncapped
        self.setup = setup or decision_setup(uncapped(case), pass_index)
        s = self.setup
        n_t = len(s.time_s)
        periodic = s.harmonic_index.size > 1 and np.all(s.harmonic_index % case.cutting.flutes == 0)
        n_eval = n_t // case.cutting.flutes if periodic else n_t
        self.instants = np.arange(n_eval)  # one tooth period suffices when tooth-periodic
        omega = s.spindle_omega_rad_per_s * s.harmonic_index
        t = s.time_s[self.instants]
        basis = np.exp(1j * np.outer(t, omega)) * synthesis_weights(s)  # (n_i, n_h)
        # real form: Re(B c) = B_r Re(c) - B_i Im(c); acceleration basis carries -w^2
        self._basis = np.hstack([basis.real, -basis.imag])  # (n_i, 2 n_h)
        self._basis_acc = self._basis * np.concatenate([-(omega**2), -(omega**2)])[None, :]
        self._omega2 = omega**2
        self.restraint = fixture_restraint_set(case.fixture, case.analysis.friction_facets)
        com = np.array([m.center_of_mass_m for m in s.masses])
        g = np.stack([pr.gravity_wrench for pr in s.problems])  # about the CoM: pure force
        self._gravity = np.concatenate([g[:, :3], np.cross(com, g[:, :3])], axis=1)[:, None, :]  # (n_pos,1,6)
        n_q = s.mass_matrix.shape[-1]  # 6 for the rigid body, r for the reduced FE workpiece
        self._cut_origin = _restraint_instants(s, np.zeros((s.n_positions, len(self.instants), n_q)), self.instants)
        self._mass_t = s.rigid_mass().transpose(0, 2, 1)  # (n_pos, n_q, 6): inertial wrench per q''
        self._force_wrench_harmonics = s.rigid_wrench(s.force_harmonics)  # (n_pos, n_h, 6)
        # wrench about the CoM -> about the origin: [F ; M + r_G x F] (row-vector form)
        to_origin = np.tile(np.eye(6), (s.n_positions, 1, 1))
        to_origin[:, :3, 3:] = skew(com).transpose(0, 2, 1)
        self._to_origin = to_origin
        self.evaluations = 0
        self._chatter = None
        self.chatter_in_search = False
        self.screen = screen

    @property
    def chatter(self):
        """The pass's :class:`~clampopt.checks.chatter.deciding.PassChatter` (active positions)."""
        if self._chatter is None:
            from clampopt.checks.chatter.deciding import PassChatter

            self._chatter = PassChatter(self.case, self.setup)
        return self._chatter

    def _time(self, harm, basis):
        """Re(sum_k c_k e^{i w_k t}) at the evaluation instants, (n_pos, n_i, 6)."""
        return np.matmul(basis, np.concatenate([harm.real, harm.imag], axis=1))

    def _response(self, fc: np.ndarray) -> _Response:
        """Statics along the pass, the dynamics and the steady-state response (docs/model.md
        Sections 3-6) at the evaluation instants; contact displacements in local frames."""
        case, s = self.case, self.setup
        statics = static_along_pass(s, fc)
        dyn = pass_dynamics(case, s, fc, statics)
        qh = harmonic_response(s, dyn, self.quasi_static)
        q = self._time(qh, self._basis)
        acc = np.zeros_like(q) if self.quasi_static else self._time(qh, self._basis_acc)
        n_pos, n_i = q.shape[:2]
        d = np.matmul(q, s.wrench).reshape(n_pos, n_i, case.fixture.n_contacts, 3)
        return _Response(statics, dyn, qh, acc, d)

    @staticmethod
    def _liftoff(r: _Response) -> _LiftOff:
        """Lift-off, eq. (23a): ``Delta_z(t) = d_z(t) - delta_z <= 0``; ratio ``d_z / delta_z``."""
        delta = r.statics.normal_approach_m[:, None, :]  # (n_pos, 1, n_c)
        dz = r.contact_displacement_m[..., 2]
        liftoff_m = (dz - delta).max(axis=(0, 1))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio_pos = np.where(delta > 0, dz / delta, np.inf).max(axis=1)
        return _LiftOff(liftoff_m, ratio_pos.max(axis=0), ratio_pos)

    def _slip(self, r: _Response) -> _Slip:
        """Local slip, eq. (23b), force form: ``|Q(t)| <= mu P(t)`` with ``P(t)`` from the
        nonlinear normal law at the approach ``delta_z - d_z(t)`` and ``Q(t) = Q - k_t d_t(t)``."""
        laws, st, d = self.setup.problems[0].laws, r.statics, r.contact_displacement_m
        p_t = laws.normal_force_n(st.normal_approach_m[:, None, :] - d[..., 2])
        q_t = st.tangential_force_n[:, None] - st.stiffness_n_per_m[:, None, :, :2] * d[..., :2]
        qn = np.linalg.norm(q_t, axis=-1)
        mu_p = laws.friction_coefficient * p_t
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio_pos = np.where(mu_p > 0, qn / mu_p, np.where(qn > 0, np.inf, 0.0)).max(axis=1)
        return _Slip((qn - mu_p).max(axis=(0, 1)), ratio_pos.max(axis=0), ratio_pos, p_t.min(axis=(0, 1)))

    def _restraint(self, r: _Response, fc: np.ndarray) -> np.ndarray:
        """Restraint load factor ``lambda`` at each sampled position (n_pos,): the largest
        factor on the machining load (cutting + inertia -M q'') that the contact forces can
        still balance with gravity (closed form, :func:`clampopt.checks.restraint.load_factor`)."""
        s, fx = self.setup, self.case.fixture
        inertial = -np.matmul(r.acceleration, self._mass_t)  # -M q'' about the CoM
        w_m = self._cut_origin + np.matmul(inertial, self._to_origin)
        # Fourier coefficients of the machining load (about the origin) for the bound
        w_h = self._force_wrench_harmonics + self._omega2[None, :, None] * np.matmul(r.harmonics, self._mass_t)
        w_h = np.matmul(w_h, self._to_origin)
        return load_factor(self.restraint, fc, self._gravity[:, 0], w_m, fx.min_locator_force_n, harmonics=w_h)

    def __call__(self, clamp_forces_n, all_checks: bool = True) -> Margins:
        """The checks the criterion needs (all of them, and chatter, with ``all_checks``) and
        the criterion's verdict."""
        self.evaluations += 1
        fx = self.case.fixture
        n_c, n_pos = fx.n_contacts, self.setup.n_positions
        fc = np.asarray(clamp_forces_n, float)
        r = self._response(fc)
        lift = self._liftoff(r)
        if all_checks or self.rule.needs("slip"):
            slip = self._slip(r)
        else:
            nan = np.full(n_c, np.nan)
            slip = _Slip(nan, nan, np.zeros((n_pos, n_c)), nan)
        if all_checks or self.rule.needs("restraint"):
            lam_pos = self._restraint(r, fc)
            r_idx = int(np.argmin(lam_pos))
            lam_min = float(lam_pos[r_idx])
        else:
            lam_pos, r_idx, lam_min = np.full(n_pos, np.nan), 0, np.nan
        static_lifted = r.statics.normal_force_n.min(axis=0) <= 1e-6 * max(fc.max(), 1.0)
        yield_u = (r.statics.normal_force_n / fx.laws.yield_force_n).max(axis=0)
        checks = Checks(
            names=fx.names, liftoff_m=lift.liftoff_m, liftoff_ratio=lift.ratio,
            liftoff_ratio_along_pass=lift.ratio_along_pass, slip_ratio=slip.ratio,
            slip_ratio_along_pass=slip.ratio_along_pass, restraint_load_factor=lam_min,
            static_lifted=static_lifted, yield_utilization=yield_u, yield_enforced=fx.enforce_yield,
            chatter_decides=False)
        decides = self.case.analysis.chatter_decides
        verdict_c = None
        if all_checks:  # every position that cuts, eigenvalues
            verdict_c = self.chatter.check(r.dyn, exact=True)
        elif not self.chatter_in_search:
            decides = False  # chatter is a lazy constraint: the answer's full evaluation decides it
        elif decides and self.rule.verdict(checks).stable:  # last, and only where the rest holds
            verdict_c = self.chatter.check_active(r.dyn)
        chatter_rho = float("nan") if verdict_c is None else verdict_c.max_spectral_radius
        chatter_ok = None if verdict_c is None else verdict_c.stable
        v = self.rule.verdict(replace(checks, chatter_spectral_radius=chatter_rho, chatter_stable=chatter_ok,
                                      chatter_decides=decides))
        return Margins(
            clamp_forces_n=fc, criterion=self.criterion, liftoff_m=lift.liftoff_m, liftoff_ratio=lift.ratio,
            slip_n=slip.slip_n, slip_ratio=slip.ratio, worst_position_index=v.worst_position_index,
            restraint_load_factor=lam_min, restraint_position_index=r_idx, restraint_along_pass=lam_pos,
            static_lifted=static_lifted, yield_utilization=yield_u,
            min_normal_force_n=slip.min_normal_force_n, stable=v.stable, limiting_check=v.limiting_check,
            limiting_contact=v.limiting_contact, violation=v.violation, utilization=v.utilization,
            names=fx.names, chatter_spectral_radius=chatter_rho, chatter_stable=chatter_ok,
            yield_enforced=fx.enforce_yield, liftoff_ratio_along_pass=lift.ratio_along_pass,
            slip_ratio_along_pass=slip.ratio_along_pass if np.any(np.isfinite(slip.ratio)) else None,
            chatter_decides=decides, chatter=verdict_c)

    def rank_key(self, margins: Margins):
        """The criterion's lexicographic ordering key (:meth:`Criterion.rank_key`)."""
        return self.rule.rank_key(margins)

    def batch(self, clamp_forces_n, all_checks: bool = False) -> list[Margins]:
        """Evaluate several candidates (rows); infeasible statics give an unstable margin."""
        out = []
        for f in np.atleast_2d(clamp_forces_n):
            try:
                out.append(self(f, all_checks=all_checks))
            except StaticInfeasibleError:
                out.append(infeasible_margins(self.case, f, self.criterion))
        return out


def uncapped(case: Case) -> Case:
    """The case with the yield cap taken out of the statics (``contact_yield: enforce`` then
    decides in the criterion, :func:`clampopt.checks.criteria.yield_excess`)."""
    if not case.fixture.enforce_yield:
        return case
    return replace(case, fixture=replace(case.fixture, enforce_yield=False))


def infeasible_margins(case: Case, clamp_forces_n, criterion: str) -> Margins:
    """Margins of clamp forces for which no static equilibrium exists (nothing computed)."""
    n = case.fixture.n_contacts
    nan = np.full(n, np.nan)
    return Margins(
        clamp_forces_n=np.asarray(clamp_forces_n, float), criterion=get_criterion(criterion).name, liftoff_m=nan,
        liftoff_ratio=nan, slip_n=nan, slip_ratio=nan, worst_position_index=np.zeros(n, int),
        restraint_load_factor=-np.inf, restraint_position_index=0, restraint_along_pass=np.array([-np.inf]),
        static_lifted=np.ones(n, bool), yield_utilization=nan, min_normal_force_n=nan, stable=False,
        limiting_check="static", limiting_contact="static equilibrium", violation=np.inf, utilization=np.inf,
        names=case.fixture.names, statically_feasible=False)
