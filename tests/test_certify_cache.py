"""The nonlinear oracle's cache of ray-search checks (clampopt.study.certify): a "holds" on
the active set is forgotten when a new position joins the set (found with the four-clamp
example configs/pocket-pads.yaml, where a stale "holds" made every confirmation fail)."""

from types import SimpleNamespace

import numpy as np

from clampopt.study.certify import NonlinearOracle


def test_new_active_position_invalidates_cached_holds():
    oracle = NonlinearOracle(None, SimpleNamespace(n_positions=3))
    calls = []

    def one(f, p):  # position 2 fails below 10 N, the others hold
        calls.append(p)
        return not (p == 2 and f[0] < 10.0)

    oracle._one = one
    oracle.chatter_holds = lambda f, full=False: None  # chatter not deciding here (analysis.chatter: report)
    oracle.order = [0]
    assert oracle.check(np.array([5.0])) == (True, None)  # the active set {0} holds
    oracle._fail(2)  # a confirmation found position 2 failing
    assert oracle.check(np.array([5.0])) == (False, 2)
    assert oracle.check(np.array([20.0])) == (True, None)
    n = len(calls)
    assert oracle.check(np.array([20.0])) == (True, None) and len(calls) == n  # cached while the set stands
