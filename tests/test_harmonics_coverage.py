"""The fast checks' kept harmonics against every harmonic of the force's time grid
(clampopt.checks.harmonics, docs/model.md 6.1 "The harmonics kept")."""

from __future__ import annotations

import numpy as np
import pytest

from clampopt.checks.harmonics import MISSED_NOTE, every_harmonic, harmonics_coverage
from clampopt.io.config import modified
from clampopt.model.response import harmonic_response, pass_dynamics, pass_setup, to_time


def test_every_harmonic_reproduces_the_sampled_force_exactly(pocket):
    """With every harmonic up to Nyquist the quasi-static response (q = K^-1 f) back in time
    is K^-1 f(t) at every sample (the FFT's identity); with 4 of 32 tooth harmonics it is not."""
    few = modified(pocket, {"analysis": {"harmonics": 4, "sample_spacing_mm": 100.0}})
    setup = pass_setup(few, 1)
    forces = np.asarray(few.fixture.nominal_clamp_forces_n, float)
    dyn = pass_dynamics(few, setup, forces)
    exact = np.linalg.solve(dyn.stiffness_matrix[:, None], setup.generalized_force[..., None])[..., 0]
    full = every_harmonic(setup)
    q = to_time(full, harmonic_response(full, dyn, quasi_static=True))
    np.testing.assert_allclose(q, exact, rtol=0, atol=1e-12 * np.abs(exact).max())
    kept = to_time(setup, harmonic_response(setup, dyn, quasi_static=True))
    assert np.abs(kept - exact).max() > 1e-3 * np.abs(exact).max()


def test_a_resonant_harmonic_above_the_kept_band_is_missed_and_noted(pocket):
    """configs/pocket.yaml keeps all 32 tooth harmonics its 64 steps a tooth hold: nothing is
    missed. At 1545 rpm (4 teeth: 103 Hz) the second tooth harmonic sits on the 206 Hz fixture
    mode: keeping one harmonic misses that resonance (measured +135 %) and notes it; keeping
    two carries it (1.4 % left, no note)."""
    forces = np.asarray(pocket.fixture.nominal_clamp_forces_n, float)
    cover = harmonics_coverage(pocket, pass_setup(pocket, 1), forces)
    assert (cover.kept, cover.available) == (32, 32)
    assert cover.missed == 0.0 and cover.note() is None
    out = []
    for h in (1, 2):
        c = modified(pocket, {"analysis": {"harmonics": h, "lobes_min_rpm": 1000}, "cutting": {"spindle_speed_rpm": 1545}})
        out.append(harmonics_coverage(c, pass_setup(c, 1), forces))
    one, two = out
    assert one.kept == 1 and one.peak_all_n == pytest.approx(two.peak_all_n, rel=1e-12)
    assert one.missed > 1.0 and "analysis.harmonics" in one.note()
    assert abs(two.missed) < MISSED_NOTE and two.note() is None


def test_the_fast_checks_time_basis_is_the_inverse_fft(pocket):
    """The evaluator's synthesis from one-sided harmonics (mean and Nyquist bin once, every
    other twice) equals numpy's irfft at its instants, for any coefficients: configs/pocket.yaml
    keeps all 32 tooth harmonics of its 256-sample revolution, the last one the Nyquist bin
    (counted twice before: its real part doubled)."""
    from clampopt.checks.stability import PassEvaluator

    ev = PassEvaluator(pocket, 1, "liftoff-restraint")
    s = ev.setup
    assert s.harmonic_index[-1] == len(s.time_s) // 2
    rng = np.random.default_rng(3)
    c = rng.normal(size=len(s.harmonic_index)) + 1j * rng.normal(size=len(s.harmonic_index))
    c[0] = c[0].real
    ours = ev._basis @ np.concatenate([c.real, c.imag])
    np.testing.assert_allclose(ours, to_time(s, c[None, :, None])[0, ev.instants, 0], rtol=0, atol=1e-12)
