"""Optimiser (docs/model.md Section 8): the PSO update of the paper's eqs. (26)-(27),
reproducibility, agreement with the deterministic grid, infeasibility. (The pass-by-pass
schedule under make -j is tests/test_continuation.py's, since issue 29.)"""


import h5py
import numpy as np
import pytest

from clampopt.cli import main
from clampopt.study.optimize import Settings, inertia_weight, optimize, pso_step
from clampopt.checks.stability import PassEvaluator

from .conftest import POCKET


def test_pso_step_follows_eqs_26_27():
    rng = np.random.default_rng(7)
    x = np.array([[2000.0, 3000.0], [5000.0, 1500.0]])
    v = np.array([[10.0, -20.0], [0.0, 5.0]])
    pbest = np.array([[2500.0, 2800.0], [4000.0, 2000.0]])
    gbest = np.array([3000.0, 2500.0])
    w, c1, c2 = 0.7, 1.0, 1.0
    x_new, v_new = pso_step(x, v, pbest, gbest, w, c1, c2, np.random.default_rng(7), 1000.0, 8000.0)
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    v_ref = w * v + c1 * r1 * (pbest - x) + c2 * r2 * (gbest - x)
    assert v_new == pytest.approx(v_ref)
    assert x_new == pytest.approx(x + v_ref)


def test_pso_step_keeps_particles_in_bounds():
    x = np.array([[7900.0, 1100.0]])
    x_new, v_new = pso_step(x, np.array([[500.0, -500.0]]), x, x[0], 1.0, 0.0, 0.0, np.random.default_rng(0),
                            1000.0, 8000.0)
    assert x_new == pytest.approx(np.array([[8000.0, 1000.0]]))
    assert v_new == pytest.approx(np.zeros((1, 2)))


def test_inertia_weight_falls_linearly():
    s = Settings(max_iterations=50)
    assert inertia_weight(0, s) == pytest.approx(0.9)
    assert inertia_weight(49, s) == pytest.approx(0.4)
    assert inertia_weight(25, s) == pytest.approx(0.9 - 0.5 * 25 / 49)


def test_same_seed_same_result(pocket):
    ev = PassEvaluator(pocket, 1)
    s = Settings.from_spec(pocket.spec.optimizer, method="pso", particles=8, max_iterations=4, seed=3)
    a, b = optimize(ev, s), optimize(ev, s)
    assert a.clamp_forces_n == pytest.approx(b.clamp_forces_n, rel=0, abs=0)
    assert a.history_gbest_norm_n == pytest.approx(b.history_gbest_norm_n, rel=0, abs=0)
    c = optimize(ev, Settings.from_spec(pocket.spec.optimizer, method="pso", particles=8, max_iterations=4, seed=4))
    assert not np.array_equal(c.history_gbest_clamp_forces_n, a.history_gbest_clamp_forces_n)


@pytest.mark.slow
@pytest.mark.parametrize("k", [1, 480])
def test_pso_agrees_with_grid_and_optimum_is_tight(pocket, k):
    """Two independent methods (stochastic PSO, deterministic grid) find the same minimum
    norm within 1 % (the PSO stops at its 1e-3 tolerance after a few stalled iterations)."""
    ev = PassEvaluator(pocket, k)
    s = Settings.from_spec(pocket.spec.optimizer)
    p = optimize(ev, s, "pso")
    g = optimize(ev, s, "grid")
    assert p.stable and g.stable
    assert p.norm_n == pytest.approx(g.norm_n, rel=0.01)
    # the optimum sits on its limit: it holds, and 3 % less in both clamps does not
    assert ev(g.clamp_forces_n).stable
    assert not ev(0.97 * g.clamp_forces_n).stable


def test_infeasible_ceiling_exits_4_and_writes_file(tmp_path, capsys):
    out = tmp_path / "opt.h5"
    code = main(["optimize", str(POCKET), "--criterion", "liftoff-restraint", "--method", "pso",
                 "--upper-bound-n", "1500", "--upper-bound-ceiling-n", "2000",
                 "--particles", "6", "--max-iterations", "3", "-o", str(out), "--no-plots", "--quiet"])
    err = capsys.readouterr().err
    assert code == 4
    assert "no stable clamp forces up to the bound ceiling 2000 N" in err and "least-violating candidate" in err
    with h5py.File(out) as f:
        assert not f["optimize/stable"][()]
        assert f["optimize/upper_bound_n"][()] == pytest.approx(2000.0)


def test_optimize_cli_writes_layout(tmp_path, capsys, pocket):
    """A short run (6 particles, 3 iterations, seed 0) up to 12 kN finds stable forces: exit 0.
    Its forces are re-checked by an independent evaluation, and cannot beat the grid
    optimum of pass 1 (|F| = 9801 N, test_pso_agrees_with_grid_and_optimum_is_tight)."""
    out = tmp_path / "opt.h5"
    assert main(["optimize", str(POCKET), "--criterion", "liftoff-restraint", "--method", "pso",
                 "--particles", "6", "--max-iterations", "3", "--upper-bound-n", "12000",
                 "-o", str(out), "--quiet"]) == 0
    with h5py.File(out) as f:
        forces = f["optimize/clamp_forces_n"][()]
        assert f["optimize/stable"][()]
        assert f["optimize/norm_n"][()] == pytest.approx(np.linalg.norm(forces), rel=1e-12)
        assert f["optimize/norm_n"][()] >= 9801.0 * (1 - 1e-3)  # grid optimum, to its 1 N grid tolerance
        assert f["optimize/upper_bound_n"][()] == pytest.approx(12000.0)  # no growth needed
        assert f["optimize/evaluations"][()] > 0
        assert f["optimize/history/gbest_norm_n"].shape == (3,)  # one entry per iteration
        assert np.all(np.diff(f["optimize/history/gbest_norm_n"][()]) <= 0)  # gbest never worsens
        for name in ("clamp_forces_n", "norm_n", "stable", "method", "criterion", "evaluations", "upper_bound_n",
                     "history/gbest_norm_n", "history/gbest_clamp_forces_n"):
            assert f"optimize/{name}" in f, name
        assert f["optimize/history/gbest_clamp_forces_n"].shape == (3, 2)
        assert f["stability/restraint_load_factor"][()] >= 1.0  # stable under the default criterion
    assert PassEvaluator(pocket, 1)(forces).stable
    assert out.with_suffix(".png").exists()
