"""Inverse of the normal contact law of a Hertz contact in series with linear springs
(docs/model.md Section 2, paper eq. (22) with the series springs of eq. (13)).

``delta = kappa P^(2/3) + lin P``; with ``s = P^(1/3)``: ``lin s^3 + kappa s^2 = delta``,
convex and increasing in ``s``. Each term alone gives an upper bound of ``s``, so Newton's
method started from the smaller one decreases monotonically to the root (quadratic
convergence). ``P = 0`` when ``delta <= 0`` (separation).

The kernel specialises per law by the form of its normal term: ``kappa > 0`` is the Hertz
power law (the spherical tip), ``kappa = 0`` a law linear with separation (the flat pad,
the measured spring), ``P = delta / lin``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Newton iterations at most, and the relative step at which they stop
NEWTON_ITERATIONS = 30
NEWTON_REL_STEP = 1e-15


@njit(cache=True)
def series_force(approach_m, kappa, lin):
    """P from ``delta = kappa P^(2/3) + lin P`` for one contact (0 when ``delta <= 0``)."""
    if approach_m <= 0.0:
        return 0.0
    if kappa == 0.0:  # linear law
        return approach_m / lin
    s = _cold_root(approach_m, kappa, lin)
    return s * s * s


@njit(cache=True)
def _cold_root(approach_m, kappa, lin):
    """``s = P^(1/3)`` of a Hertz law (``kappa > 0``, ``delta > 0``) from the smaller of the
    two terms' bounds."""
    s = math.sqrt(approach_m / kappa)
    if lin > 0.0:
        s = min(s, np.cbrt(approach_m / lin))
        s = _newton_cube_root(approach_m, kappa, lin, s)
    return s


@njit(cache=True)
def series_root_near(approach_m, kappa, lin, p_guess_n):
    """``s = P^(1/3)`` of a Hertz law (``kappa > 0``; 0 when ``delta <= 0``) by Newton's method
    started at ``p_guess^(1/3)`` (the previous time step's force; ``p_guess <= 0``: the cold
    start of :func:`series_force`). From any ``s > 0`` one Newton step of the convex
    increasing ``lin s^3 + kappa s^2 - delta`` lands at or above the root, and the iteration
    decreases monotonically from there: the same root to the same relative step, in 1-2
    iterations instead of 5-7 when the force changes little. ``s`` itself is returned because
    the tangential stiffness needs ``P^(-1/3)``: no cube root is taken for it."""
    return series_root_warm(approach_m, kappa, lin, np.cbrt(p_guess_n) if p_guess_n > 0.0 else 0.0)


@njit(cache=True)
def series_root_warm(approach_m, kappa, lin, s_guess):
    """:func:`series_root_near` from ``s_guess = P_guess^(1/3)`` itself (``<= 0``: the cold
    start): the integrator keeps the last step's root, so no cube root is taken."""
    if approach_m <= 0.0:
        return 0.0
    if lin <= 0.0 or s_guess <= 0.0:
        return _cold_root(approach_m, kappa, lin)
    return _newton_cube_root(approach_m, kappa, lin, s_guess)


@njit(cache=True)
def _newton_cube_root(approach_m, kappa, lin, s):
    """Newton's method for ``s = P^(1/3)`` from ``s``; stops when the step is at most
    ``NEWTON_REL_STEP s`` in magnitude (a first step from below the root is negative)."""
    for _ in range(NEWTON_ITERATIONS):
        f = (lin * s + kappa) * s * s - approach_m
        df = (3.0 * lin * s + 2.0 * kappa) * s
        step = f / df
        s -= step
        if abs(step) <= NEWTON_REL_STEP * s:
            break
    return s


@njit(cache=True)
def series_normal_force(approach_m, kappa, lin):
    """:func:`series_force` for (n, n_c) approaches and per-contact ``kappa``, ``lin`` (n_c,)."""
    out = np.zeros(approach_m.shape)
    for r in range(approach_m.shape[0]):
        for i in range(approach_m.shape[1]):
            out[r, i] = series_force(approach_m[r, i], kappa[i], lin[i])
    return out


def series_normal_force_reference(approach_m, kappa, lin):
    """Numpy reference of :func:`series_normal_force`, vectorised over any shape
    (contacts on the last axis): the same Newton iteration, run until every entry has
    converged (converged entries are frozen)."""
    d = np.asarray(approach_m, float)
    kappa = np.broadcast_to(np.asarray(kappa, float), d.shape)
    lin = np.broadcast_to(np.asarray(lin, float), d.shape)
    pos = d > 0.0
    dd = np.where(pos, d, 1.0)
    linear = kappa == 0.0
    with np.errstate(divide="ignore"):
        s = np.sqrt(dd / np.where(linear, 1.0, kappa))
    iterate = pos & (lin > 0.0) & ~linear
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(iterate, np.minimum(s, np.cbrt(dd / np.where(lin > 0.0, lin, 1.0))), s)
    active = iterate.copy()
    for _ in range(NEWTON_ITERATIONS):
        if not active.any():
            break
        f = (lin * s + kappa) * s * s - dd
        df = (3.0 * lin * s + 2.0 * kappa) * s
        step = np.where(active, f / np.where(active, df, 1.0), 0.0)
        s = s - step
        active &= ~(step <= NEWTON_REL_STEP * s)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(linear, dd / lin, s * s * s)
    return np.where(pos, p, 0.0)
