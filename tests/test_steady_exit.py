"""The nonlinear check's steady-state exit (docs/model.md Section 7, check 4) and the
warm-started Newton solve of the normal contact law: a run stopped at its periodic steady
state gives the full run's verdict, and the minimum normal force within the margin the exit
claims; the warm start finds the same root of ``lin P + kappa P^(2/3) = delta``."""

from __future__ import annotations

import numpy as np
import pytest

from clampopt.checks.nonlinear import simulate_nonlinear
from clampopt.io.config import load_config
from clampopt.kernels.contact import series_force, series_root_near
from clampopt.kernels.steady import STEADY_MARGIN
from clampopt.model.response import pass_setup
from tests.conftest import ROOT


def test_warm_started_newton_finds_the_root_of_the_series_law():
    """From any previous force (far below, near, far above the root) the warm start solves
    ``lin P + kappa P^(2/3) = delta`` to the cold start's precision."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        kappa = 10 ** rng.uniform(-8, -6)  # m / N^(2/3): Hertz contacts of steel on aluminium
        lin = 10 ** rng.uniform(-10, -8)  # m / N
        p_true = 10 ** rng.uniform(0, 4.5)
        delta = lin * p_true + kappa * p_true ** (2 / 3)
        cold = series_force(delta, kappa, lin)
        for guess in (p_true * 1e-3, p_true * 0.97, p_true * 1.01, p_true * 50.0):
            warm = series_root_near(delta, kappa, lin, guess) ** 3
            assert abs(lin * warm + kappa * warm ** (2 / 3) - delta) <= 1e-9 * delta
            assert warm == pytest.approx(cold, rel=1e-9)
    assert series_root_near(-1e-9, 1e-7, 1e-9, 100.0) == 0.0  # separated
    assert series_root_near(1e-6, 1e-7, 1e-9, 0.0) ** 3 == pytest.approx(series_force(1e-6, 1e-7, 1e-9), rel=1e-14)


CASES = {  # config, pass, forces near its certified answer (docs/validation.md, docs/robustness.md)
    "pocket pass 1": ("pocket.yaml", 1, [7845.0, 15161.0]),
    "pocket pass 480": ("pocket.yaml", 480, [4453.0, 1000.0]),
    "pads pass 480": ("pocket-pads-robust.yaml", 480, [2470.0, 2455.0, 3530.0, 1657.0]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_steady_state_exit_keeps_the_full_runs_verdict(name):
    """Below, at and above the answer: the same verdict as 20 revolutions at every position;
    where it stops early, the minimum normal force within a tenth of its margin (the exit's
    claim: the changes still to come are at most 1 / STEADY_MARGIN of min P), and the runs
    that hold well above the answer stop early (else the exit would buy nothing)."""
    cfg, k, forces = CASES[name]
    case = load_config(ROOT / "configs" / cfg)
    setup = pass_setup(case, k)
    positions = range(0, setup.n_positions, 6)  # every sixth, from the pass start
    early = 0
    for scale in (0.9, 1.0, 1.5):
        f = np.asarray(forces) * scale
        for p in positions:
            full = simulate_nonlinear(case, setup, p, f)
            fast = simulate_nonlinear(case, setup, p, f, stop_at_failure=True, stop_at_steady_state=True)
            assert fast.stable == full.stable, (scale, p)
            if full.stable and fast.revolutions < full.revolutions:
                early += scale == 1.5
                gap = np.abs(fast.min_normal_force_n - full.min_normal_force_n)
                assert np.all(gap <= full.min_normal_force_n / STEADY_MARGIN), (scale, p)
    assert early >= len(positions) // 2
