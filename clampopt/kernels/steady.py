"""The arbiter's steady-state exit (docs/model.md Section 7, check 4, *Early exits*): whether a
run of :func:`clampopt.kernels.nonlinear.integrate_contact_nonlinear` has reached its periodic
steady state with the verdict "holds" at the end of a revolution, from its per-revolution
statistics. Compiled with numba; called by the integrator once a revolution."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


#: the steady-state exit's contraction: the change of min / max P from one revolution to the
#: next must be at most this factor times the larger of the two changes before it (and the
#: regenerative defect must shrink by it), so that the changes still to come sum to at most
#: ``2 STEADY_RATIO / (1 - STEADY_RATIO)`` times the last
STEADY_RATIO = 0.8
#: ... and the smallest relative normal force must stand this many times above that sum
STEADY_MARGIN = 10.0


@njit(cache=True)
def _p_change(min_p, max_p, p_scale_n, r):
    """The largest change of a contact's min or max P from revolution ``r - 1`` to ``r``,
    relative to its force scale."""
    d = 0.0
    for i in range(min_p.shape[1]):
        d = max(d, abs(min_p[r, i] - min_p[r - 1, i]) / p_scale_n[i], abs(max_p[r, i] - max_p[r - 1, i]) / p_scale_n[i])
    return d


@njit(cache=True)
def _steady(r, s, min_p, max_p, slip_rev, sep_rev, mean_q, regen, defect, out_of_cut, r_max):
    """The run has reached its periodic steady state at the end of revolution ``r``, with the
    verdict "holds" decided (docs/model.md Section 7, check 4, steady-state exit). From the
    transient on no contact separated; each contact's slip per revolution changed by at most
    ``steady_rel_tol`` of itself (cyclic micro-slip) or shrank by ``STEADY_RATIO`` (the slip of
    the entry dying out) in each of the last two revolutions; the change
    ``D_r`` of every contact's min and max P from the revolution before is at most
    ``steady_rel_tol`` of its force scale and contracts, ``D_r <= STEADY_RATIO max(D_(r-1),
    D_(r-2))``, so the changes to come sum to at most ``2 D_r STEADY_RATIO / (1 -
    STEADY_RATIO)``, and every min P stands ``STEADY_MARGIN`` times above that; the drift
    over the verdict's window is at most a tenth of its tolerance (at every contact, bounded
    by ``|dq_t| + |dq_r| arm``); regenerative: no tooth out of the cut since the transient and
    the defect contracting by ``STEADY_RATIO`` a revolution (or below its floor)."""
    t = s.steady_transient_rev
    if t < 0 or r < max(s.steady_first_rev, t + 3):
        return False
    n_c = min_p.shape[1]
    for k in range(t, r + 1):
        for i in range(n_c):
            if sep_rev[k, i] > 0 or min_p[k, i] <= 0.0:
                return False
    for k in range(r - 1, r + 1):  # each contact's slip a revolution settles (cyclic micro-slip) or dies out
        for i in range(n_c):
            now, before = slip_rev[k, i], slip_rev[k - 1, i]
            if abs(now - before) > s.steady_rel_tol * now and now > STEADY_RATIO * before:
                return False
    p_rel = np.inf
    for i in range(n_c):
        p_rel = min(p_rel, min_p[r, i] / s.p_scale_n[i])
    d_now = _p_change(min_p, max_p, s.p_scale_n, r)
    if d_now > s.steady_rel_tol or d_now > STEADY_RATIO * max(_p_change(min_p, max_p, s.p_scale_n, r - 1),
                                                              _p_change(min_p, max_p, s.p_scale_n, r - 2)):
        return False
    if p_rel <= STEADY_MARGIN * 2.0 * d_now * STEADY_RATIO / (1.0 - STEADY_RATIO):
        return False
    w = min(s.drift_window, r - t)
    dt_sq = 0.0
    dr_sq = 0.0
    for a in range(3):
        dt_sq += (mean_q[r, a] - mean_q[r - w, a]) ** 2
        dr_sq += (mean_q[r, a + 3] - mean_q[r - w, a + 3]) ** 2
    # mean_q holds each revolution's sum over its steps (divided at the end of the run)
    drift = (math.sqrt(dt_sq) + math.sqrt(dr_sq) * s.arm_m) / (w * s.steps_per_rev)
    if drift > 0.1 * s.drift_tol_m:
        return False
    if regen:
        for k in range(t, r + 1):
            if out_of_cut[k] > 0:
                return False
        floor = s.defect_floor_rel * r_max
        if defect[r] > floor and (defect[r] > STEADY_RATIO * defect[r - 1]
                                  or defect[r - 1] > STEADY_RATIO * defect[r - 2]):
            return False
    return True
