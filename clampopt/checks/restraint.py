"""Restraint check (docs/model.md Section 7, check 3): can the fixture balance the load?

At every instant some contact forces (locators ``P >= P_min``, tangential forces in their
friction cones, clamps at their clamp force) must balance gravity, the cutting force and the
inertial load ``-M q''``; the margin ``lambda`` is the largest factor on the machining load
(cutting + inertia) that can still be balanced (holds when ``>= 1``).

The check is a linear programme per instant in its plain form (friction cones as inscribed
polygons). Here it is evaluated in closed form: the loads the fixture can balance form the
convex polyhedron ``C(F) = sum_j F_j Z_j + cone(locator friction cones)``, whose facet
normals do not depend on the clamp forces (the normal fan of a Minkowski sum does not change
when its positive summands are scaled) and whose facet offsets are linear in them. The facets
are found once per fixture (convex hull of the homogenised generators), after which
``lambda(t)`` at every instant is a matrix product and a minimum. ``tests/`` check it against
``scipy.optimize.linprog`` on random loads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from clampopt.kernels.restraint import FacetLoads, InstantLP, call_bounded_min_ratio, call_instant_lp_min
from clampopt.model.fixture import Fixture, wrench_matrix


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


FACET_MAX_CLAMPS = 0
"""Up to this many clamps ``auto`` uses the closed-form facets, above it the linear programme
per instant (:class:`LinearRestraint`). The Minkowski sum's vertex count grows as
``n_sides^n_clamps`` (measured set-up: 0.6 s for two clamps, 24 s for three, > 150 s for
four), the LP's size linearly in the number of contacts, and the LP is faster for two clamps
too (400 random candidates of the pocket's pass 1, interleaved in one process: 3.0 / 5.0 ms
min / median against 4.2 / 8.7 ms for the facets, same verdict on all, load factors equal to
1e-10), so ``auto`` is the LP for every fixture; ``facets`` stays selectable as the
cross-check."""


@dataclass(frozen=True)
class LinearRestraint:
    """The restraint check as a linear programme per instant (docs/model.md Section 7,
    check 3): ``max lambda`` over locator friction-cone edge weights ``alpha >= 0`` and clamp
    polygon weights ``beta_j >= 0, sum_k beta_jk = 1`` with
    ``sum alpha_i g_i + sum_j F_j sum_k beta_jk z_jk + lambda w_m(t) = -w_g - P_min sum n_i``
    (the same polygons, scaling and conservative ``P_min`` as :class:`RestraintSet`, hence the
    same ``lambda``). Solved by :func:`clampopt.kernels.restraint.instant_lp_min`, a dense
    simplex warm-started from the previous instant's optimal basis; set-up and evaluation grow
    polynomially with the number of contacts."""

    locator_generators: np.ndarray  # (6, n_loc * n_sides) scaled wrenches of the friction-cone edges
    clamp_generators: np.ndarray  # (n_clamps, n_sides, 6)
    locator_normals: np.ndarray  # (6,) sum of the locators' normal wrenches (scaled)
    length_scale_m: float
    n_sides: int

    def scale(self, wrench) -> np.ndarray:
        w = np.array(wrench, float)
        w[..., 3:] /= self.length_scale_m
        return w

    def programme(self, clamp_forces_n, gravity_wrench, machining_wrench, min_locator_force_n: float = 0.0):
        """The standard-form LP bundle (:class:`~clampopt.kernels.restraint.InstantLP`), scaled
        by the largest clamp force so that every entry is O(1)."""
        fc = np.asarray(clamp_forces_n, float)
        n_cl, n_s = self.clamp_generators.shape[:2]
        s = max(float(np.abs(fc).max(initial=0.0)), 1.0)
        n_loc = self.locator_generators.shape[1]
        a = np.zeros((6 + n_cl, n_loc + n_cl * n_s))
        a[:6, :n_loc] = self.locator_generators
        for j in range(n_cl):
            a[:6, n_loc + j * n_s: n_loc + (j + 1) * n_s] = self.clamp_generators[j].T * (fc[j] / s)
            a[6 + j, n_loc + j * n_s: n_loc + (j + 1) * n_s] = 1.0
        g = self.scale(gravity_wrench).reshape(-1, 6)
        b = np.zeros((len(g), 6 + n_cl))
        b[:, :6] = (-g - min_locator_force_n * self.locator_normals) / s
        b[:, 6:] = 1.0
        m = self.scale(machining_wrench)
        loads = np.zeros(m.shape[:2] + (6 + n_cl,))
        loads[..., :6] = m / s
        return InstantLP(a, b, loads, 1e-10)


def linear_restraint(fixture: Fixture, n_sides: int = 8, length_scale_m: float = 0.15) -> LinearRestraint:
    """:class:`LinearRestraint` of a fixture (cost linear in the number of contacts)."""
    gen = contact_generators(fixture, n_sides, length_scale_m)
    nl = fixture.n_locators
    w0 = wrench_matrix(fixture.positions_m, fixture.frames, np.zeros(3))
    w0[3:] /= length_scale_m
    normals = sum(w0[:, 3 * i + 2] for i in range(nl))
    return LinearRestraint(gen[:nl].reshape(-1, 6).T.copy(), gen[nl:].copy(), np.asarray(normals, float),
                           length_scale_m, n_sides)


def load_factor(rset, clamp_forces_n, gravity_wrench, machining_wrench,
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
    and ``2 |c_k|`` on the rest.

    A :class:`LinearRestraint` gives the same minimum by a linear programme per instant (the
    harmonic bound is not needed)."""
    if isinstance(rset, LinearRestraint):
        return call_instant_lp_min(rset.programme(clamp_forces_n, gravity_wrench, machining_wrench,
                                                  min_locator_force_n))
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
    best = call_bounded_min_ratio(FacetLoads(np.ascontiguousarray(bound), np.ascontiguousarray(slack),
                                        np.ascontiguousarray(y), np.ascontiguousarray(m), float(tiny)))
    return np.where(bad, -np.inf, best)


_RESTRAINT_SETS: dict = {}  # (id(fixture), n_sides, method) -> (fixture, set); the fixture is kept so its id stays unique


def fixture_restraint_set(fixture: Fixture, n_sides: int, method: str = "auto") -> "RestraintSet | LinearRestraint":
    """:func:`restraint_set` (``method`` 'facets') or :func:`linear_restraint` ('lp'), computed
    once per fixture object and polygon size (the facets depend only on the layout, friction
    and polygon, not on the pass or the clamp forces). 'auto': the closed-form facets up to
    :data:`FACET_MAX_CLAMPS` clamps (faster there), the LP above."""
    if method == "auto":
        method = "facets" if fixture.n_clamps <= FACET_MAX_CLAMPS else "lp"
    if method not in ("facets", "lp"):
        raise ValueError(f"restraint method {method!r}: one of auto, facets, lp")
    key = (id(fixture), n_sides, method)
    if key not in _RESTRAINT_SETS:
        if len(_RESTRAINT_SETS) >= 8:
            _RESTRAINT_SETS.clear()
        build = restraint_set if method == "facets" else linear_restraint
        _RESTRAINT_SETS[key] = (fixture, build(fixture, n_sides))
    return _RESTRAINT_SETS[key][1]
