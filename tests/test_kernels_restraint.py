"""The restraint kernels (:mod:`clampopt.kernels.restraint`) against their references: the
facets' branch and bound against brute force, the linear programme per instant against
``scipy.optimize.linprog``, and the instants the gauge bound skips against solving every one
(seeded random programmes shaped like the restraint check's)."""

from __future__ import annotations

import numpy as np
import pytest

from clampopt.kernels.restraint import (FacetLoads, InstantLP, bounded_min_ratio, bounded_min_ratio_reference,
                                       call_bounded_min_ratio, call_instant_lp_min, instant_lp_min,
                                       instant_lp_min_reference)



def test_bounded_min_ratio_matches_brute_force():
    rng = np.random.default_rng(30)
    n_f, n_g, n_t = 60, 7, 50
    y = rng.normal(0.0, 1.0, (n_f, 6))
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    m = rng.normal(0.0, 1.0, (n_g, n_t, 6)) + rng.normal(0.0, 1.0, (n_g, 1, 6))
    m[-1] = 0.0  # a group without machining load: inf
    slack = rng.uniform(0.0, 5.0, (n_f, n_g))
    slack[3, 2] = 0.0  # a facet already at its limit
    centre = m.mean(axis=1)
    radius = np.linalg.norm(m - centre[:, None, :], axis=2).max(axis=1)
    upper = -(y @ centre.T) + radius[None, :]
    tiny = 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(upper > tiny, slack / upper, np.inf)
    fl = FacetLoads(bound, slack, y, m, tiny)
    got = bounded_min_ratio(fl)
    ref = bounded_min_ratio_reference(fl)
    np.testing.assert_allclose(got, ref, rtol=1e-14)
    assert np.array_equal(call_bounded_min_ratio(fl), got)
    assert got[-1] == np.inf and got[2] == 0.0
    # loose (zero) bounds make the search exhaustive: same answer
    np.testing.assert_allclose(bounded_min_ratio(fl._replace(bound=np.zeros_like(bound))), ref, rtol=1e-14)


def test_instant_lp_matches_linprog_on_random_programmes():
    """The warm-started simplex (``instant_lp_min``) against ``scipy.optimize.linprog`` on
    random restraint-shaped LPs: 6 wrench rows + 3 convexity rows, 30 cone columns, 3 x 8
    polygon columns; right-hand sides feasible at lambda = 0 by construction; loads with a
    drift along the instants (as a pass) and one group without load (inf)."""
    rng = np.random.default_rng(31)
    n_cone, n_cl, n_s, n_g, n_t = 30, 3, 8, 5, 40
    a = np.zeros((6 + n_cl, n_cone + n_cl * n_s))
    a[:6] = rng.normal(0.0, 1.0, (6, a.shape[1]))
    for j in range(n_cl):
        a[6 + j, n_cone + j * n_s: n_cone + (j + 1) * n_s] = 1.0
    x0 = np.concatenate([rng.uniform(0, 1, n_cone)] + [rng.dirichlet(np.ones(n_s)) for _ in range(n_cl)])
    b = np.tile(a @ x0, (n_g, 1))  # convexity rows: 1
    b[:, :6] = np.array([a[:6] @ np.concatenate([rng.uniform(0, 1, n_cone), x0[n_cone:]]) for _ in range(n_g)])
    loads = np.zeros((n_g, n_t, 6 + n_cl))
    phase = np.linspace(0, 2 * np.pi, n_t)[:, None]
    loads[..., :6] = rng.normal(0, 1, (n_g, 1, 6)) * np.cos(phase) + rng.normal(0, 1, (n_g, 1, 6)) * np.sin(phase)
    loads[-1] = 0.0
    lp = InstantLP(a, b, loads, 1e-10)
    got = call_instant_lp_min(lp)
    ref = instant_lp_min_reference(lp)
    assert got[-1] == np.inf and ref[-1] == np.inf
    np.testing.assert_allclose(got, ref, rtol=1e-6)


def _restraint_shaped_lp(rng, n_g=8, n_t=64, n_cone=24, n_cl=2, n_s=8):
    """A random restraint-shaped LP (6 wrench rows, a convexity row a clamp): locator columns
    pushing up, clamp columns down (a bounded load factor), weights feasible by construction
    (half of them slightly apart, as along a pass, half strongly), loads of three harmonics."""
    a = np.zeros((6 + n_cl, n_cone + n_cl * n_s))
    a[:6] = rng.normal(0.0, 1.0, (6, a.shape[1]))
    a[2, :n_cone] = np.abs(a[2, :n_cone]) + 0.3
    a[2, n_cone:] = -np.abs(a[2, n_cone:]) - 0.3
    for j in range(n_cl):
        a[6 + j, n_cone + j * n_s: n_cone + (j + 1) * n_s] = 1.0
    x0 = np.concatenate([rng.uniform(0, 1, n_cone)] + [rng.dirichlet(np.ones(n_s)) for _ in range(n_cl)])
    b = np.tile(a @ x0, (n_g, 1))
    half = n_g // 2
    b[:half, :6] += 1e-3 * rng.normal(0.0, 1.0, (half, 6)) * np.abs(b[:half, :6]).max()
    b[half:, :6] = np.array([a[:6] @ np.concatenate([rng.uniform(0, 1, n_cone), x0[n_cone:]])
                             for _ in range(n_g - half)])
    phase = 2 * np.pi * np.arange(n_t)[:, None] / n_t
    loads = np.zeros((n_g, n_t, 6 + n_cl))
    for k in (1, 2, 5):
        loads[..., :6] += (rng.normal(0, 1, (n_g, 1, 6)) * np.cos(k * phase)
                           + rng.normal(0, 1, (n_g, 1, 6)) * np.sin(k * phase)) / k
    return InstantLP(a, b, loads, 1e-10)


@pytest.mark.parametrize("seed", [37, 38, 39])
def test_pruned_instants_give_the_full_scans_minimum(seed):
    """The restraint LP solved only at the instants the gauge bound cannot rule out
    (``instant_lp_min(prune=True)``, the default) against every instant solved and against
    ``linprog``: weights slightly apart (the direction gauges carried from group to group) and
    strongly apart (solved afresh), a group without load (inf) and one whose weight cannot be
    held (-inf); and it does skip instants."""
    rng = np.random.default_rng(seed)
    lp = _restraint_shaped_lp(rng)
    loads, b = lp.loads.copy(), lp.b.copy()
    loads[3] = 0.0  # no machining load: lambda unbounded
    b[5, 2] = -1e3 * np.abs(b).max()  # a pull down beyond what the clamps (bounded) can balance
    lp = lp._replace(loads=loads, b=b)
    counts = np.zeros(1, np.int64)
    pruned, full = instant_lp_min(lp, True, counts), instant_lp_min(lp, False)
    ref = instant_lp_min_reference(lp)
    assert full[3] == np.inf and full[5] == -np.inf and np.all(np.isfinite(np.delete(full, [3, 5])))
    np.testing.assert_allclose(pruned, full, rtol=1e-9)
    np.testing.assert_allclose(pruned, ref, rtol=1e-6)
    assert counts[0] < 0.8 * lp.loads.shape[0] * lp.loads.shape[1]  # the bound skipped instants
    one = lp._replace(loads=lp.loads[:, :1])  # a single instant a group
    np.testing.assert_allclose(instant_lp_min(one, True), instant_lp_min_reference(one), rtol=1e-6)


def test_pruning_keeps_to_its_preconditions_and_a_rank_deficient_fixture():
    """Convexity rows of ``b`` that differ between groups (the direction gauges cannot be
    carried) and a load in the convexity rows (no bound: every instant solved) give the full
    scan's minimum; so does an ``A`` that cannot produce one wrench component (an artificial
    stays basic at zero after phase 1 and must not carry the load's component there: lambda is
    0 at the instants loading it)."""
    rng = np.random.default_rng(35)
    lp = _restraint_shaped_lp(rng)
    b = lp.b.copy()
    b[1::2, 6:] *= rng.uniform(0.2, 0.9, (b[1::2].shape[0], b.shape[1] - 6))
    for case in (lp._replace(b=b), lp._replace(loads=lp.loads + 0.01 * (np.arange(lp.loads.shape[2]) >= 6))):
        np.testing.assert_allclose(instant_lp_min(case, True), instant_lp_min_reference(case), rtol=1e-6)
    a, b, loads = lp.a.copy(), lp.b.copy(), lp.loads.copy()
    a[1], b[:, 1] = 0.0, 0.0
    loads[:, rng.uniform(size=loads.shape[1]) < 0.5, 1] = 0.0
    degenerate = InstantLP(a, b, loads, 1e-10)
    ref = instant_lp_min_reference(degenerate)
    for prune in (True, False):
        np.testing.assert_allclose(instant_lp_min(degenerate, prune), ref, rtol=1e-6, atol=1e-9)
