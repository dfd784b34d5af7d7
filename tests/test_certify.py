"""Certified clamp forces: the search against closed forms, and the pocket example's answer
against the nonlinear check run independently at every sampled position."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from clampopt.checks.nonlinear import simulate_pass_nonlinear
from clampopt.study.certify import RaySearch, certify, scan_directions

from .conftest import POCKET


class RegionOracle:
    """Holds where ``F . n_k >= c_k`` for some k (a union of half-spaces): the minimum norm in
    the positive orthant is ``min_k c_k / |n_k|`` at ``F = c_k n_k / |n_k|^2`` (closed form)."""

    def __init__(self, normals, offsets):
        self.normals = np.asarray(normals, float)
        self.offsets = np.asarray(offsets, float)
        self.calls = 0

    def holds(self, f):
        return bool(np.any(self.normals @ np.asarray(f, float) >= self.offsets))

    def check(self, f, full=False):
        self.calls += 1
        ok = self.holds(f)
        return ok, None if ok else 0

    def confirm(self, f):
        return SimpleNamespace(stable=self.holds(f))


def _run(oracle, n, lower=1.0, upper=1e4, start=None, rel_tol=1e-3):
    lo, hi = np.full(n, lower), np.full(n, upper)
    dirs = list(scan_directions(n, lo, hi, 9 if n == 2 else 6 * n))
    guess = None
    if start is not None:
        guess = float(np.linalg.norm(start))
        dirs.insert(0, np.asarray(start, float) / guess)
    search = RaySearch(oracle, lo, hi, rel_tol, guess)
    for d in dirs:
        search.try_direction(d)
    search.refine(0.1, 1e-4)
    search.polish(rel_tol / 4)
    return search


@pytest.mark.parametrize("normal", [(1.0, 1.0), (3.0, 1.0), (1.0, 4.0)])
def test_half_plane_minimum_is_its_distance(normal):
    n = np.array(normal)
    oracle = RegionOracle([n], [1000.0])
    s = _run(oracle, 2)
    exact = 1000.0 / np.linalg.norm(n)
    assert s.best_s == pytest.approx(exact, rel=2e-3)
    assert s.best_s >= exact * (1 - 1e-12)  # the answer holds: never below the boundary
    assert np.degrees(np.arccos(s.best_d @ n / np.linalg.norm(n))) < 3.0


def test_two_branches_finds_the_global_one_from_the_other():
    # branch A (mostly F2) at norm 1000, branch B (mostly F1) at norm 800; start on A
    a, b = np.array([0.2, 1.0]), np.array([1.0, 0.3])
    oracle = RegionOracle([a, b], [1000.0 * np.linalg.norm(a), 800.0 * np.linalg.norm(b)])
    s = _run(oracle, 2, start=a * 1000.0 / np.linalg.norm(a))
    assert s.best_s == pytest.approx(800.0, rel=2e-3)
    assert s.best_d[0] > s.best_d[1]


def test_three_clamps_and_a_box_face():
    # the unconstrained minimum (direction (1, 0.05, 0.05)) lies below the lower bound of F2,
    # F3 = 100 N: the box-constrained minimum is on that face, found by projection
    n = np.array([1.0, 0.05, 0.05])
    oracle = RegionOracle([n], [1000.0])
    s = _run(oracle, 3, lower=100.0)
    # exact: minimise |F| with n.F = 1000, F2 = F3 = 100 -> F1 = (1000 - 10) / 1
    f1 = 1000.0 - 0.05 * 200.0
    exact = math.sqrt(f1**2 + 2 * 100.0**2)
    assert s.best_s == pytest.approx(exact, rel=5e-3)
    f = s.best_s * s.best_d
    assert np.all(f >= 100.0 * (1 - 1e-9)) and oracle.holds(f)


def test_failures_are_cheap_against_the_incumbent():
    # every scanned direction that does not beat the incumbent costs one check
    oracle = RegionOracle([[1.0, 1.0]], [1000.0])
    s = _run(oracle, 2)
    beaten = [f for f in s.found if not math.isfinite(f)]
    assert len(beaten) >= 5
    assert oracle.calls < 150


def test_certified_first_pass_holds_everywhere_and_097_fails(pocket, certified_first_pass):
    setup, res = certified_first_pass
    assert res.stable
    # independent re-run of the nonlinear check at every sampled position
    at = simulate_pass_nonlinear(pocket, setup, res.clamp_forces_n)
    assert at.stable_at.all() and len(at.stable_at) == setup.n_positions
    below = simulate_pass_nonlinear(pocket, setup, 0.97 * res.clamp_forces_n)
    assert not below.stable
    assert res.below_fails_at >= 0 and not below.stable_at[res.below_fails_at]
    # the fast-criterion optimum [2008, 9595] N is not certified (docs/results.md): the answer is larger
    assert res.norm_n > 9802.0


@pytest.mark.slow
def test_no_direction_beats_the_certified_answer_by_3_percent(pocket, certified_first_pass):
    """Sixteen directions spread over the quadrant: the points of norm 0.97 and 0.8 ||F*|| on
    each fail the full nonlinear simulation (every position, no early exit). The criteria need
    not be monotone along a ray (docs/model.md 8.4), so two scales a ray are checked. (Until
    issue 29 this bisected ten rays to 1 %: 75 s for eight integrations a ray; this is 32.)"""
    setup, res = certified_first_pass
    for th in np.linspace(math.atan2(1000, 64000), math.atan2(64000, 1000), 18)[1:-1]:
        for scale in (0.97, 0.8):
            forces = scale * res.norm_n * np.array([math.cos(th), math.sin(th)])
            assert 1000.0 <= forces.min() and forces.max() <= 64000.0  # inside the search box
            assert not simulate_pass_nonlinear(pocket, setup, forces).stable, \
                f"direction {np.degrees(th):.1f} deg holds at {forces.round()} N"


@pytest.mark.slow
def test_refine_writes_the_refined_forces_as_the_answer(tmp_path):
    """``--refine nonlinear`` under a fast criterion: the answer is the refined force (it holds
    the nonlinear check everywhere), the fast optimum is kept under /optimize/linear."""
    import h5py

    from clampopt.cli import main

    out = tmp_path / "opt.h5"
    assert main(["optimize", str(POCKET), "--criterion", "liftoff-restraint", "--method", "rays",
                 "--refine", "nonlinear", "-o", str(out), "--no-plots", "--quiet"]) == 0
    with h5py.File(out) as f:
        answer = f["optimize/clamp_forces_n"][()]
        linear = f["optimize/linear/clamp_forces_n"][()]
        scale = f["optimize/refine/scale"][()]
        assert answer == pytest.approx(f["optimize/refine/clamp_forces_n"][()], rel=1e-12)
        assert answer == pytest.approx(scale * linear, rel=1e-12) and scale > 1.5
        assert f["optimize/stable"][()] and f["optimize/refine/check/stable_at"][()].all()
        assert f["optimize/linear/norm_n"][()] == pytest.approx(9801.5, rel=2e-3)  # the fast optimum


def test_certified_cli_answer_holds_in_simulate_nonlinear(tmp_path, capsys):
    """The issue's acceptance: the forces `optimize --pass first` prints hold in
    `simulate --nonlinear` at every position (the default criterion is the certified one)."""
    import h5py

    from clampopt.cli import main

    out = tmp_path / "opt.h5"
    assert main(["optimize", str(POCKET), "--pass", "first", "-o", str(out), "--no-plots", "--quiet"]) == 0
    with h5py.File(out) as f:
        assert f["optimize/criterion"][()].decode() == "nonlinear"
        forces = f["optimize/clamp_forces_n"][()]
        assert f["optimize/nonlinear/stable_at"][()].all()
        assert f["optimize/linear/criterion"][()].decode() == "liftoff-restraint"
        assert f["optimize/nonlinear/below_fails_at"][()] >= 0
    sim = tmp_path / "sim.h5"
    text = ",".join(f"{v:.6f}" for v in forces)
    assert main(["simulate", str(POCKET), "--pass", "first", "--clamp-forces", text, "--nonlinear",
                 "-o", str(sim), "--no-plots"]) == 0
    with h5py.File(sim) as f:
        assert f["simulate/nonlinear/stable"][()]
        assert f["simulate/nonlinear/stable_at"][()].all()


class PassOracle(RegionOracle):
    """A region oracle over several 'positions' that each hold on their own half-plane: the
    search sees only the positions that failed so far, the confirmation sees all of them
    (as the nonlinear check's active set and certificate)."""

    def __init__(self, normals, offsets):
        super().__init__(normals, offsets)
        self.order = []
        self.simulations = 0

    def holds_at(self, f):
        return self.normals @ np.asarray(f, float) >= self.offsets

    def check(self, f, full=False):
        self.calls += 1
        ok = self.holds_at(f)
        idx = range(len(ok)) if (full or not self.order) else self.order
        for p in idx:
            if not ok[p]:
                if p not in self.order:
                    self.order.insert(0, p)
                return False, p
        return True, None

    def confirm(self, f):
        ok = self.holds_at(f)
        for p in np.flatnonzero(~ok):
            if p not in self.order:
                self.order.insert(0, int(p))
        return SimpleNamespace(stable=bool(ok.all()), stable_at=ok)


def _certify_with(oracle, lower, upper, start=None):
    case = SimpleNamespace(fixture=SimpleNamespace(n_clamps=len(lower), capped_clamps=lambda f: []))
    return certify(case, None, np.asarray(lower, float), np.asarray(upper, float), start_n=start, oracle=oracle)


def test_certify_outer_loop_every_position_and_bounds():
    """Two 'positions' (half-planes that must both hold): the answer is their intersection's
    closest point; it holds at both, lies in the bounds, and 0.97 x it fails (closed form)."""
    n1, n2 = np.array([1.0, 0.2]), np.array([0.2, 1.0])
    oracle = PassOracle([n1, n2], [3000.0, 3000.0])
    res = _certify_with(oracle, [1000, 1000], [64000, 64000], start=[2000.0, 9000.0])
    exact = np.linalg.solve(np.array([n1, n2]), [3000.0, 3000.0])  # both active: (2500, 2500)
    assert res.stable and oracle.holds_at(res.clamp_forces_n).all()
    assert res.norm_n == pytest.approx(np.linalg.norm(exact), rel=0.02)
    assert np.all(res.clamp_forces_n >= 1000.0) and res.below_fails_at >= 0


def test_certify_answer_on_a_lower_bound_never_goes_below_it():
    """The minimum lies on the F2 = 1000 N face; 0.97 x the answer leaves the bounds and holds
    there: the answer stays in the bounds (was: searched below the bound)."""
    oracle = PassOracle([[1.0, 0.0]], [2000.0])  # holds for F1 >= 2000 N whatever F2
    res = _certify_with(oracle, [1000, 1000], [64000, 64000])
    assert res.stable and np.all(res.clamp_forces_n >= 1000.0 - 1e-9)
    assert res.clamp_forces_n[1] == pytest.approx(1000.0, abs=1.0)
    assert res.clamp_forces_n[0] == pytest.approx(2000.0, rel=0.02)


def test_certify_reports_nothing_holds_only_when_the_bounds_fail():
    oracle = PassOracle([[1.0, 1.0]], [1e6])  # needs |F| ~ 7e5 N: beyond 64 kN
    res = _certify_with(oracle, [1000, 1000], [64000, 64000])
    assert not res.stable and "no clamp forces within the bounds" in res.message
