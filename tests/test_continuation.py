"""Continuation across passes and the shop-floor schedule (issue 16, items 1 and 3).

* the continued answer of a pass does not depend on the range, chunking or ``-j`` that
  produced it (anchors are global, every other pass continues from the same predecessor);
* on 20 passes spread over the study the continued answer's norm is within 1 % of the
  per-pass grid reference, and no continued pass jumps branch;
* the step schedule's cut is the exact optimum (against enumeration of every cut), and
  every step and the constant forces hold at every pass they cover, checked by the
  ``stability`` command on each.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from clampopt.cli import main
from clampopt.runs.optimize import (NOT_STORED, continues, optimize_options, run_optimize, run_optimize_passes,
                                    stored_answers)
from clampopt.study import steps

from .conftest import POCKET, ROOT


@pytest.fixture(scope="module")
def fast_case():
    from clampopt.io.config import load_config

    return load_config(POCKET)


def _forces(runs) -> dict[int, np.ndarray]:
    return {r.pass_index: r.result.clamp_forces_n for r in runs}


def test_anchor_passes_are_global_and_the_others_continue(fast_case):
    o = optimize_options(fast_case, criterion="liftoff-restraint")
    assert o.settings.global_search_every == 16
    assert [k for k in range(1, 50) if not continues(o, k)] == [1, 17, 33, 49]
    assert not any(continues(optimize_options(fast_case, method="pso"), k) for k in range(1, 40))
    assert not any(continues(optimize_options(fast_case, global_search_every=1), k) for k in range(1, 40))


def test_continued_answer_independent_of_range_and_of_stored_predecessors(fast_case, tmp_path):
    """Pass 20 computed in the range 17-22, alone (its chain 17-19 recomputed), and from a
    stored pass 19: bit-identical answers."""
    o = optimize_options(fast_case, criterion="liftoff-restraint")
    whole = _forces(run_optimize_passes(fast_case, list(range(17, 23)), o))
    alone = _forces(run_optimize_passes(fast_case, [20, 21], o))
    for k in (20, 21):
        assert np.array_equal(whole[k], alone[k])
    # the predecessor read back from its result file (as --skip-existing and other chunks do)
    run19 = run_optimize(fast_case, 19, o, start=None)  # pass 19 computed globally: a different start
    path = tmp_path / "results" / "pocket" / "pass-019" / "optimize.h5"
    path.parent.mkdir(parents=True)
    assert stored_answers(fast_case, o, tmp_path / "results")(19) is NOT_STORED
    chained19 = next(iter(run_optimize_passes(fast_case, [19], o)))
    chained19.write(path)
    got = stored_answers(fast_case, o, tmp_path / "results")(19)
    assert np.array_equal(got.clamp_forces_n, whole[19])
    from_file = _forces(run_optimize_passes(fast_case, [20], o, stored=stored_answers(fast_case, o, tmp_path / "results")))
    assert np.array_equal(from_file[20], whole[20])
    with h5py.File(path) as f:
        assert f["optimize/continuation/mode"][()].decode() in ("local", "fallback")
        assert int(f["optimize/continuation/from_pass"][()]) == 18
    assert run19.continuation.mode == "global"


@pytest.mark.slow
def test_continuation_agrees_with_the_grid_reference_on_10_passes(fast_case):
    """10 passes at every offset class from their anchor (0, 15; 1, 14; 3, 12; 5, 10; 7, 8), two
    on each of five continued chains spread over the study (anchors 1, 113, 225, 337, 449): the
    continued norm is within 1 % of the per-pass grid optimum; along each chain no pass jumps
    branch (norm within 5 % of its neighbours' mean). (Until this stop one chain a target, 85
    continued passes instead of 64; 20 passes every 24th until issue 29.)"""
    o = optimize_options(fast_case, criterion="liftoff-restraint")
    # a 40 N grid step: its norm within 0.03 % of the 4 N grid's at pass 97 (1.2 s against 2.2 s a pass)
    grid = optimize_options(fast_case, method="grid", criterion="liftoff-restraint", grid_tolerance_n=40.0)
    pairs = [(0, 15), (1, 14), (3, 12), (5, 10), (7, 8)]
    worst, checked = 0.0, 0
    for i, offsets in enumerate(pairs):
        anchor = 1 + 112 * i
        chain = list(run_optimize_passes(fast_case, list(range(anchor, anchor + max(offsets) + 1)), o))
        norms = np.array([r.result.norm_n for r in chain])
        for j in range(1, len(norms) - 1):
            assert abs(norms[j] / (0.5 * (norms[j - 1] + norms[j + 1])) - 1) < 0.05, (anchor, anchor + j)
        for off in offsets:
            k = anchor + off
            ref = run_optimize(fast_case, k, grid).result
            assert chain[off].pass_index == k and chain[off].result.stable and ref.stable
            rel = chain[off].result.norm_n / ref.norm_n - 1
            worst, checked = max(worst, abs(rel)), checked + 1
            assert abs(rel) < 0.01, (k, chain[off].result.clamp_forces_n, ref.clamp_forces_n)
    assert checked == 10
    print(f"largest continued/grid norm difference over {checked} passes: {100 * worst:.2f} %")


def _make(cfg, results, *args):
    env = dict(os.environ, CI="1")
    return subprocess.run(["make", "-C", str(ROOT), "all-passes", f"CONFIG={cfg}", "VENV_DEP=",
                           f"BIN={Path(sys.executable).parent}", f"RESULTS={results}",
                           "OPTIMIZE_ARGS=--no-margins", *args],  # the margins are tested in test_uncertainty
                          env=env, capture_output=True, text=True, check=True)


@pytest.mark.slow
def test_same_schedule_for_j1_and_j2_in_chunks_starting_mid_block(tmp_path):
    """Passes 1-20 of the fast-criterion study (anchors 1 and 17): -j1 in one chunk and -j2 in
    chunks of 7 (chunks starting mid-block, the case that needs the chain back to the anchor):
    identical per-pass answers and steps, the study folder's layout, nothing in the checkout's
    results/. (Issue 29: test_optimize's -j1/-j2 study of 4 certified passes merged here, and
    the third run, chunks of 16 starting on anchors, dropped: they need nothing from before.)"""
    d = yaml.safe_load(POCKET.read_text())
    d["analysis"]["criterion"] = "liftoff-restraint"
    out = {}
    for name, args in (("one", ("-j1", "CHUNK=20")), ("seven", ("-j2", "CHUNK=7"))):
        folder = tmp_path / name
        folder.mkdir()
        cfg = folder / "study.yaml"
        cfg.write_text(yaml.safe_dump(d))
        _make(cfg, folder / "results", "PASSES=1-20", "SCHEDULE_ARGS=--steps 3", *args)
        assert sorted(p.name for p in (folder / "results" / "study").iterdir()) == [
            *(f"pass-{k:03d}" for k in range(1, 21)), "schedule.csv", "schedule.h5", "schedule.png"]
        with h5py.File(folder / "results" / "study" / "schedule.h5") as f:
            out[name] = (f["schedule/clamp_forces_n"][()], f["schedule/steps/clamp_forces_n"][()],
                         f["schedule/constant/clamp_forces_n"][()])
    for a, b in zip(out["one"], out["seven"]):
        assert np.array_equal(a, b)
    assert not (ROOT / "results" / "study").exists()  # RESULTS in tmp_path, never the checkout's results/


# --- the step schedule -------------------------------------------------------------------

def _brute_force_cost(forces, starts, k_max):
    n = len(forces)
    best = np.inf
    inner = [s for s in starts if s > 0]
    for k in range(0, min(k_max, len(inner) + 1)):
        for cut in itertools.combinations(inner, k):
            b = [0, *cut, n]
            best = min(best, sum((b[i + 1] - b[i]) * np.linalg.norm(forces[b[i]:b[i + 1]].max(axis=0))
                                 for i in range(len(b) - 1)))
    return best


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 9), st.integers(1, 5), st.integers(0, 10_000), st.booleans())
def test_step_cut_is_the_exact_optimum(n, k_max, seed, by_level):
    """The dynamic programme's cut costs what the best of every possible cut costs."""
    rng = np.random.default_rng(seed)
    forces = rng.uniform(1000, 9000, (n, 2))
    level = np.sort(rng.integers(1, 4, n)) if by_level else np.arange(n)
    segs = steps.plan_segments(forces, level, k_max)
    assert len(segs) <= k_max and segs[0][0] == 0 and segs[-1][1] == n
    assert all(a[1] == b[0] for a, b in zip(segs, segs[1:]))
    cost = sum((i1 - i0) * np.linalg.norm(forces[i0:i1].max(axis=0)) for i0, i1 in segs)
    starts = steps._block_starts(level, k_max)
    assert all(i0 in starts for i0, _ in segs)
    assert cost == pytest.approx(_brute_force_cost(forces, list(starts), k_max), rel=1e-12)


def test_one_step_per_level_and_verification_raises_a_non_monotone_failure():
    """K = levels gives one step per level at the maximum of its answers; a pass that fails
    at the maximum (non-monotone criterion) raises only its step, until it holds."""
    forces = np.array([[1000, 5000], [1200, 4800], [3000, 2000], [2800, 2100.0]])
    level = np.array([1, 1, 2, 2])
    segs = steps.segments_of(np.arange(1, 5), forces, level, 2)
    assert [(s.first_pass, s.last_pass) for s in segs] == [(1, 2), (3, 4)]
    assert np.array_equal(segs[0].clamp_forces_n, [1200, 5000])

    def holds(tasks):  # pass 2 needs C1 >= 1300 (its own answer holds, the max does not)
        return [not (k == 2 and f[0] < 1300) for k, f in tasks]

    out = steps.verify(segs, holds, np.array([64000.0, 64000.0]))
    assert out[0].verified and out[0].raises == 2 and out[0].clamp_forces_n[0] >= 1300
    assert out[1].verified and out[1].raises == 0
    stuck = steps.verify(steps.segments_of(np.arange(1, 5), forces, level, 2), holds, np.array([1250.0, 64000.0]))
    assert not stuck[0].verified and stuck[0].failing_passes == [2]


@pytest.mark.slow
def test_steps_and_constant_hold_at_every_pass_by_the_stability_command(tmp_path, capsys):
    """Fast-criterion passes 1-6 and a 2-step schedule: each step's forces and the constant
    forces, given to ``clampopt stability`` at each pass they cover, are stable (exit 0)."""
    d = yaml.safe_load(POCKET.read_text())
    d["analysis"]["criterion"] = "liftoff-restraint"
    cfg = tmp_path / "small.yaml"
    cfg.write_text(yaml.safe_dump(d))
    assert main(["optimize", str(cfg), "--pass", "1-6", "--quiet", "--no-plots"]) == 0
    assert main(["schedule", str(cfg), "--pass", "1-6", "--steps", "2", "--workers", "1", "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "step schedule: 2 steps (2 verified" in out
    path = tmp_path / "results" / "small" / "schedule.h5"
    with h5py.File(path) as f:
        st_ = f["schedule/steps"]
        rows = [(int(a), int(b), fr) for a, b, fr in zip(st_["first_pass"][()], st_["last_pass"][()],
                                                          st_["clamp_forces_n"][()])]
        rows.append((1, 6, f["schedule/constant/clamp_forces_n"][0]))
        answers = f["schedule/clamp_forces_n"][()]
    for first, last, fr in rows:
        assert np.all(fr >= answers[first - 1:last].max(axis=0) - 1e-9)
        for k in range(first, last + 1):
            code = main(["stability", str(cfg), "--pass", str(k), "--clamp-forces", ",".join(f"{v:.0f}" for v in fr),
                         "-o", str(tmp_path / f"s{k}.h5"), "--no-plots"])
            assert code == 0, (k, fr)
    csv = (path.with_suffix(".csv")).read_text().splitlines()
    assert csv[0].startswith("pass,level,C1_answer_n,C2_answer_n,C1_step_n") and len(csv) == 7


@pytest.mark.parametrize("criterion,forces,expected", [("liftoff-restraint", [2038, 9587], True),
                                                       ("liftoff-restraint", [6830, 4330], False),
                                                       ("nonlinear", [7845, 15161], True),
                                                       ("nonlinear", [6830, 4330], False)])
def test_holds_is_the_stability_verdict(fast_case, criterion, forces, expected):
    """The schedule's yes/no check equals the ``stability`` command's verdict (pass 1: the
    certified answer and the fast optimum hold, the paper's forces do not)."""
    from clampopt.runs.stability import holds, run_stability

    assert holds(fast_case, 1, forces, criterion) is expected
    assert run_stability(fast_case, 1, forces, criterion).stable is expected


def test_a_segment_on_two_branches_tries_each_branch_maximum_before_raising():
    """Answers on two branches (C1-dominant and C2-dominant): the componentwise maximum
    (both high) fails, as it does in the example between passes 113 and 224; the C2
    branch's own maximum holds at every pass and is taken, with no raise."""
    forces = np.array([[2000, 9000.0], [2100, 8800], [9000, 1500], [2050, 8900]])
    seg = steps.segments_of(np.arange(1, 5), forces, np.ones(4), 1)[0]
    assert np.array_equal(seg.clamp_forces_n, [9000, 9000])
    assert [list(c) for c in seg.candidates] == [[9000, 1500], [2100, 9000]]  # by increasing norm

    def holds(tasks):  # both clamps high fails everywhere; the C1 branch fails at the C2 passes
        return [not (f[0] > 5000 and f[1] > 5000) and not (f[0] > 5000 and k != 3) for k, f in tasks]

    out = steps.verify([seg], holds, np.array([64000.0, 64000.0]))[0]
    assert out.verified and out.raises == 0 and np.array_equal(out.clamp_forces_n, [2100, 9000])
