"""clampopt benchmarks: prints the figures; asserts nothing (tests assert correctness).

Run with ``make bench``. Each figure is the median of repeated runs on this machine.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import clampopt  # noqa: E402,F401  first: one BLAS thread, as for the clampopt command (clampopt/__init__.py)
import numpy as np  # noqa: E402

from clampopt.io.config import load_config  # noqa: E402
from clampopt.model.statics import solve_static, static_problem  # noqa: E402


def median_ms(fn, repeat: int = 50) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def bench_static(case) -> None:
    t0 = time.perf_counter()
    problem = static_problem(case.fixture, case.workpiece.at_pass(1), case.gravity_m_per_s2)
    ref = solve_static(problem, [6830, 4330])
    first = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    forces = rng.uniform(1000, 8000, size=(50, 2))
    it = iter(forces)
    cold = median_ms(lambda: solve_static(problem, next(it)), repeat=50)
    it = iter(forces)
    warm = median_ms(lambda: solve_static(problem, next(it), warm_start=ref), repeat=50)
    steps = [solve_static(problem, f).newton_steps for f in forces[:10]]
    print("static solve, pocket pass 1 (8 contacts, random clamp forces 1000-8000 N):")
    print(f"  first call incl. numba JIT load/compile   {first * 1e3:9.1f} ms")
    print(f"  cold start (frictionless load path)       {cold:9.3f} ms median")
    print(f"  warm start (previous solution given)      {warm:9.3f} ms median")
    print(f"  Newton steps per solve                    {int(np.median(steps)):9d}")


def bench_modal(case) -> None:
    from clampopt.model.modal import flexible_modal, rigid_modal, rigid_sweep

    one = median_ms(lambda: rigid_modal(case, 1, [6830, 4330]), repeat=20)
    t0 = time.perf_counter()
    sweep = rigid_sweep(case, [6830, 4330])
    t_sweep = time.perf_counter() - t0
    print("modal analysis:")
    print(f"  rigid, one pass (static solve included)   {one:9.2f} ms median")
    print(f"  rigid sweep, {len(sweep.pass_index)} passes (static incl.)   {t_sweep:9.2f} s")
    for label, size in (("default mesh", None), ("50 mm mesh", 0.05)):
        t0 = time.perf_counter()
        res = flexible_modal(case, 1, [6830, 4330], element_size_m=size)
        dt = time.perf_counter() - t0
        work = res.extras["workpiece"]
        print(f"  flexible, {label:13s} {work.n_dof:6d} DOF     {dt:9.2f} s  "
              f"(element {work.element_size_m * 1e3:g} mm, {len(res.modes.frequencies_hz)} modes, k_w included)")


def bench_simulate(case) -> None:
    from clampopt.model.response import pass_dynamics, pass_setup, static_along_pass, steady_response, time_domain

    setup = pass_setup(case, 1)
    forces = [6830, 4330]
    statics = static_along_pass(setup, forces)
    excl = median_ms(lambda: steady_response(setup, pass_dynamics(case, setup, forces, statics=statics)), 30)
    incl = median_ms(lambda: steady_response(setup, pass_dynamics(case, setup, forces)), 30)
    dyn = pass_dynamics(case, setup, forces)
    time_domain(case, setup, dyn, revolutions_per_position=1)  # JIT warm-up
    t0 = time.perf_counter()
    td = time_domain(case, setup, dyn)
    t_td = time.perf_counter() - t0
    print(f"forced vibration, pass 1 ({setup.n_positions} tool positions, {len(setup.time_s)} samples/rev, "
          f"{len(setup.harmonic_index)} harmonics):")
    print(f"  steady-state pass, static excluded        {excl:9.2f} ms median")
    print(f"  steady-state pass, static included        {incl:9.2f} ms median")
    print(f"  time domain, whole pass ({len(td.time_s)} steps)    {t_td:9.2f} s")


def bench_stability_and_optimize(case) -> None:
    from clampopt.study.optimize import Settings, optimize
    from clampopt.checks.stability import PassEvaluator

    ev = PassEvaluator(case, 1)
    ev([6830, 4330])
    rng = np.random.default_rng(0)
    forces = iter(rng.uniform(1000, 12000, size=(200, 2)))
    deciding = median_ms(lambda: ev(next(forces), all_checks=False), 100)
    forces = iter(rng.uniform(1000, 12000, size=(200, 2)))
    every = median_ms(lambda: ev(next(forces), all_checks=True), 100)
    print("stability evaluation, pass 1 (static solves, steady state, checks):")
    print(f"  deciding checks only (optimiser inner loop) {deciding:7.2f} ms median")
    print(f"  all three checks                          {every:9.2f} ms median")
    settings = Settings.from_spec(case.optimizer)
    for k in (1, case.workpiece.tool_path.n_passes):
        for method in ("pso", "grid", "rays"):
            res = optimize(PassEvaluator(case, k, "liftoff-restraint"), settings, method)
            print(f"  optimise pass {k:3d} ({method:4s}, liftoff-restraint): {res.wall_time_s:6.2f} s, "
                  f"{res.evaluations} evaluations, |F| {res.norm_n:.1f} N")
    bench_certified(case)


def bench_certified(case) -> None:
    """One certified pass (nonlinear criterion): the fast optimum (rays) and the certified search."""
    from clampopt.runs.optimize import optimize_options, run_optimize

    for method in ("rays", "pso"):
        opts = optimize_options(case, method, "nonlinear")
        for k in (1, case.workpiece.tool_path.n_passes):
            t0 = time.perf_counter()
            run = run_optimize(case, k, opts)
            wall = time.perf_counter() - t0
            c = run.certified
            print(f"  certified pass {k:3d} (fast start {method:4s}): {wall:6.2f} s in all, search {c.wall_time_s:5.2f} s, "
                  f"{c.simulations} integrations, |F| {c.norm_n:.1f} N (fast optimum {run.linear.norm_n:.1f} N)")
    from clampopt.runs.optimize import PassAnswer

    for crit in ("nonlinear", "liftoff-restraint"):
        opts = optimize_options(case, "rays", crit)
        start = PassAnswer.of(run_optimize(case, 1, opts))
        t0 = time.perf_counter()
        run = run_optimize(case, 2, opts, start=start)
        print(f"  continued pass 2 from pass 1's answer ({crit:17s}): {time.perf_counter() - t0:6.2f} s, "
              f"{run.result.evaluations} {'integrations' if crit == 'nonlinear' else 'evaluations'}, "
              f"mode {run.continuation.mode}")


#: Insperger & Stépán's 1-DOF benchmark (tests/test_chatter.py): critical depth (m) at a/D = 1
CHATTER_PUBLISHED = {5000: 0.411e-3, 6000: 0.355e-3, 8000: 0.678e-3, 10000: 0.323e-3, 15000: 0.387e-3}


def bench_chatter(case) -> None:
    """Chatter at the operating point and the 200-speed lobe diagram of pass 1 (8 DOF) for
    each discretisation, with the spectral-radius evaluations counted; the 1-DOF benchmark's
    errors and m -> 2m changes at the default intervals."""
    from clampopt.checks import chatter as ch
    from clampopt.model.response import pass_dynamics, pass_setup

    m = case.analysis.chatter_intervals
    setup = pass_setup(case, 1)
    dyn = pass_dynamics(case, setup, [6830, 4330])
    system = ch.cutting_point_system(case, setup, dyn, 0)
    speeds = np.linspace(500, 8000, 200)
    calls = [0]
    radius = ch._Speed.radius

    def counted(self, depth_m):
        calls[0] += 1
        return radius(self, depth_m)

    print(f"chatter, pass 1 ({system.n_dof} DOF, {m} intervals per tooth period):")
    ch._Speed.radius = counted
    try:
        for method, check_every, label in (("fdm", 10, "continued"), ("fdm", 1, "cold"), ("sd0", 10, "continued")):
            ch.pass_chatter(case, setup, dyn, method=method)  # JIT warm-up
            t_op = median_ms(lambda: ch.pass_chatter(case, setup, dyn, method=method), 5) / 3
            times = []
            for _ in range(3):
                calls[0] = 0
                t0 = time.perf_counter()
                ch.stability_lobes(system, speeds, ch.milling_cut(case), m, check_every=check_every, method=method)
                times.append(time.perf_counter() - t0)
            print(f"  {method:4s}: radius at the operating point {t_op:6.2f} ms a position; lobe diagram, 200 speeds, "
                  f"{label:9s} search: {statistics.median(times):5.2f} s median of 3 ({min(times):.2f}-"
                  f"{max(times):.2f}), {calls[0] / len(speeds):.1f} evaluations a speed")
    finally:
        ch._Speed.radius = radius
    slot = ch.MillingCut.from_immersion(6e8, 2e8, 2, 1.0, down_milling=True)
    tool = ch.ModalSystem.single_dof(0.03993, 922.0, 0.011, "x")
    print(f"chatter benchmark (1-DOF, a/D = 1; error against the published depth at {m} intervals, change {m} -> {2 * m}):")
    for method in ("fdm", "fdm1", "sd0"):
        cells = []
        for rpm, pub in CHATTER_PUBLISHED.items():
            a1, a2 = (ch.critical_depth(tool, rpm, slot, k, 5e-3, rtol=1e-6, method=method) for k in (m, 2 * m))
            cells.append(f"{rpm}: {(a1 / pub - 1) * 100:+6.2f} % / {abs(a2 / a1 - 1) * 100:5.2f} %")
        print(f"  {method:4s} " + "; ".join(cells))


def bench_nonlinear(case) -> None:
    from clampopt.checks.nonlinear import simulate_nonlinear
    from clampopt.model.response import pass_setup

    setup = pass_setup(case, 1)
    for regen in (False, True):
        simulate_nonlinear(case, setup, 0, [6830, 4330], regenerative=regen)  # JIT warm-up
        t_nl = median_ms(lambda: simulate_nonlinear(case, setup, 0, [7845, 15161], regenerative=regen), 9) / 1e3
        res = simulate_nonlinear(case, setup, 0, [7845, 15161], regenerative=regen)
        print(f"nonlinear contact simulation, one position, {res.revolutions} revolutions "
              f"({res.revolutions * res.steps_per_revolution} steps of {res.dt_s * 1e6:.1f} us), "
              f"{'regenerative chip + tool modes' if regen else 'kinematic drive'}: {t_nl:7.3f} s")
    t_fail = median_ms(lambda: simulate_nonlinear(case, setup, 0, [3000, 3000], stop_at_failure=True), 9) / 1e3
    print(f"  a failing position, stopped at the first separation after the transient: {t_fail:7.3f} s")
    steady = dict(stop_at_failure=True, stop_at_steady_state=True)
    t_st = median_ms(lambda: simulate_nonlinear(case, setup, 0, [7845, 15161], **steady), 9) / 1e3
    res = simulate_nonlinear(case, setup, 0, [7845, 15161], **steady)
    print(f"  the search's check, stopped at the periodic steady state ({res.revolutions} revolutions): {t_st:7.3f} s")
    # the flexible workpiece (mode acceleration, docs/model.md 7.5): the thin-walled frame's first position
    from clampopt.model.workpiece_models import decision_setup

    thin = load_config(ROOT / "configs" / "thin-wall.yaml")
    fs = decision_setup(thin, 1)
    forces = [216.0, 316.0, 242.0, 89.0]  # its certified first-pass answer
    simulate_nonlinear(thin, fs, 0, forces)  # JIT warm-up
    t_fx = median_ms(lambda: simulate_nonlinear(thin, fs, 0, forces), 9) / 1e3
    res = simulate_nonlinear(thin, fs, 0, forces)
    print(f"nonlinear contact simulation on the flexible thin wall, one position, {res.revolutions} revolutions "
          f"({res.revolutions * res.steps_per_revolution} steps of {res.dt_s * 1e6:.2f} us, "
          f"{fs.stiffness_matrix.shape[0]} reduced coordinates): {t_fx:7.3f} s")


def timed(fn, *args, **kwargs):
    """``(fn(*args, **kwargs), wall seconds)``."""
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def bench_robust() -> None:
    """One robust certified pass (the shop-floor set on ``configs/pocket.yaml``) against the
    deterministic one: first and last pass, then a continued pass (2 after 1)."""
    import dataclasses

    from clampopt.runs.optimize import PassAnswer, optimize_options, run_optimize

    case = load_config(ROOT / "configs" / "pocket.yaml", ROOT / "configs" / "uncertainty" / "shop-floor.yaml")
    det_case = dataclasses.replace(case, uncertainty=None)
    o = optimize_options(case)
    run_optimize(det_case, 1, o)  # JIT warm-up
    for k in (1, case.resolve_pass("last")):
        det, t_det = timed(run_optimize, det_case, k, o)
        rob, t_rob = timed(run_optimize, case, k, o)
        print(f"robust certified pass {k}: {t_rob:.1f} s ({rob.robust.rounds} rounds, |F| {rob.result.norm_n:.0f} N) "
              f"against deterministic {t_det:.2f} s (|F| {det.result.norm_n:.0f} N): {t_rob / t_det:.1f}x")
        if k == 1:
            first_det, first_rob = det, rob
    det2, t_det = timed(run_optimize, det_case, 2, o, start=PassAnswer.of(first_det))
    _, t_rob = timed(run_optimize, case, 2, o, start=PassAnswer.of(first_rob))
    print(f"robust certified pass 2 continued from pass 1: {t_rob:.1f} s against deterministic {t_det:.2f} s "
          f"(|F| {det2.result.norm_n:.0f} N): {t_rob / t_det:.1f}x")


def bench_chatter_check(case) -> None:
    """The deciding chatter check of one candidate (pass 1): the active positions (the search),
    every position by the norm bound (the certificate), every position by the eigenvalues
    (the reported margins)."""
    from clampopt.checks.chatter.advice import dynamics_at, max_depth
    from clampopt.checks.chatter.deciding import PassChatter
    from clampopt.checks.stability import PassEvaluator

    ev = PassEvaluator(case, 1, "liftoff-restraint")
    f = np.array([7845.0, 15161.0])
    dyn = dynamics_at(case, ev.setup, f)
    pc = PassChatter(case, ev.setup)
    active = median_ms(lambda: pc.check_active(dyn), 30)
    bound = median_ms(lambda: pc.check(dyn), 10)
    exact = median_ms(lambda: pc.check(dyn, exact=True), 10)
    depth = median_ms(lambda: max_depth(pc, dyn), 5)
    print(f"chatter check of one candidate, pass 1 ({len(pc.positions)} positions that cut, {pc.intervals} intervals): "
          f"active positions ({len(pc.active)}) {active:.1f} ms; every position, norm bound {bound:.1f} ms, "
          f"eigenvalues {exact:.1f} ms; chatter-free depth (a_p/a_lim) {depth:.0f} ms")


EXTRA_CLAMPS = [("C3", [60, 150, -100]), ("C4", [150, 60, -100]), ("C5", [125, 125, 150]),
                ("C6", [-125, -125, 150])]  # as tests/test_restraint_lp.py: side faces, top face outside the pocket


def with_clamps(n_clamps: int):
    """configs/pocket.yaml with ``n_clamps`` clamps (6 locators + n_clamps contacts)."""
    import copy

    import yaml

    from clampopt.io.config import parse_config

    d = yaml.safe_load((ROOT / "configs" / "pocket.yaml").read_text())
    d = copy.deepcopy(d)
    proto = dict(d["fixture"]["contacts"][-1])
    for name, pos in EXTRA_CLAMPS[:n_clamps - 2]:
        d["fixture"]["contacts"].append({**proto, "name": name, "position_mm": pos})
    d["fixture"]["clamp_forces_n"] = [6830, 4330] + [2000] * (n_clamps - 2)
    return parse_config(yaml.safe_dump(d), f"<{n_clamps} clamps>")


def bench_restraint() -> None:
    """Restraint check set-up (once per fixture) and one candidate's evaluation (static solves
    along the pass, steady state, lift-off and restraint) for 2, 4 and 6 clamps."""
    from clampopt.checks import restraint as rs
    from clampopt.checks.stability import PassEvaluator

    print("restraint check, pass 1 (21 positions x 64 instants), liftoff-restraint evaluation:")
    for n in (2, 4, 6):
        case = with_clamps(n)
        for method in (("facets", "lp") if n <= rs.FACET_MAX_CLAMPS else ("lp",)):
            build = rs.restraint_set if method == "facets" else rs.linear_restraint
            t0 = time.perf_counter()
            build(case.fixture, case.analysis.friction_facets)
            t_set = time.perf_counter() - t0
            rs._RESTRAINT_SETS.clear()
            ev = PassEvaluator(case, 1, "liftoff-restraint")
            ev.restraint = rs.fixture_restraint_set(case.fixture, case.analysis.friction_facets, method)
            f0 = np.array(case.fixture.nominal_clamp_forces_n, float)
            ev(f0, all_checks=False)  # JIT warm-up
            rng = np.random.default_rng(0)
            cand = f0 * rng.uniform(0.8, 1.6, size=(40, n))
            t_eval, t_resp = [], []
            for f in cand:  # interleaved: the same machine load for both figures
                t0 = time.perf_counter()
                ev(f, all_checks=False)
                t1 = time.perf_counter()
                ev._response(f)
                t_eval.append(t1 - t0)
                t_resp.append(time.perf_counter() - t1)
            print(f"  {n} clamps ({6 + n:2d} contacts), {method:6s}: set-up {t_set * 1e3:8.1f} ms, evaluation "
                  f"{1e3 * statistics.median(t_eval):6.1f} ms median, {1e3 * min(t_eval):5.1f} ms min "
                  f"(statics + response alone {1e3 * statistics.median(t_resp):5.1f} ms median)")
            if method == "lp":
                bench_lp_pruning(ev, cand)


def bench_lp_pruning(ev, candidates) -> None:
    """The restraint LP kernel alone on each candidate's programme: only the instants the gauge
    bound cannot rule out (the default) against every instant, alternately (same load)."""
    from clampopt.checks import restraint as rs
    from clampopt.kernels.restraint import InstantLP, instant_lp_min

    captured = []
    real = rs.call_instant_lp_min
    rs.call_instant_lp_min = lambda lp: captured.append(InstantLP(*lp)) or real(lp)
    try:
        for f in candidates:
            ev(f, all_checks=False)
    finally:
        rs.call_instant_lp_min = real
    t = {True: [], False: []}
    for lp in captured:
        for prune in (True, False):
            t0 = time.perf_counter()
            instant_lp_min(lp, prune)
            t[prune].append(time.perf_counter() - t0)
    print(f"      the LP kernel alone: {1e3 * statistics.median(t[True]):5.2f} ms median, the instants the gauge "
          f"bound rules out skipped; every instant solved {1e3 * statistics.median(t[False]):5.2f} ms")


def bench_toolpath(case) -> None:
    """G-code tool paths: removal of a whole program from the Z-map, engagement per sampled
    position, peak memory (goals of issue 17: <= 10 s, <= 0.2 ms, <= 2 GiB)."""
    import resource
    import tempfile
    import tracemalloc

    from clampopt.io.build import box_m
    from clampopt.toolpath.engagement import engagement_at
    from clampopt.toolpath.passes import build_gcode_tool_path
    from clampopt.toolpath.stripes import stripe_program

    spec = case.spec
    block = box_m(spec.workpiece.block)
    with tempfile.TemporaryDirectory() as tmp:
        program = Path(tmp) / "stripes.nc"
        program.write_text(stripe_program(case))
        programs = [("stripe program of configs/pocket.yaml", program),
                    ("offset-contour program of configs/pocket-gcode.yaml",
                     ROOT / "configs" / "programs" / "pocket-offset.nc")]
        print("G-code tool paths (Z-map cells 0.5 mm, the default):")
        for label, path in programs:
            zero = (0, 0, 0) if path == program else (0, 0, 150)

            def build():
                return build_gcode_tool_path(path, zero, block, 0.0127, 4, 2500.0, 0.5e-3, "moves",
                                             block.lower_m - 1, block.upper_m + 1)

            build()  # compiled kernels loaded
            t0 = time.perf_counter()
            tp = build()
            t_build = time.perf_counter() - t0
            tracemalloc.start()
            build()
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            removal = median_ms(lambda: [tp.zmap_before(len(tp.rows))], repeat=3) / 1e3
            n_moves = len(tp.rows)
            print(f"  {label}: {n_moves} moves, {tp.n_passes} passes")
            print(f"    read, check, remove every move (load)   {t_build:9.2f} s  (peak traced memory "
                  f"{peak / 2**20:.0f} MiB)")
            print(f"    removal of the whole program alone      {removal:9.2f} s")
            k = tp.n_passes // 2
            p = tp.passes[k - 1]
            c = p.cutting[len(p.cutting) // 2]
            from clampopt.toolpath.source import pass_frame_rows

            frame = pass_frame_rows((1.0, 0.0), True)
            us = np.linspace(0.05, 0.95, 40)
            it = iter(np.tile(us, 10))
            eng = median_ms(lambda: engagement_at(tp.index, c, float(next(it)), frame, block, 0.0127, 1e-4),
                            repeat=200)
            t0 = time.perf_counter()
            samples = tp.pass_samples(k, case.analysis.sample_spacing_m, 2700.0)
            t_pass = time.perf_counter() - t0
            print(f"    engagement at one position (pass {k})     {eng:9.3f} ms median")
            print(f"    pass {k} sampled: {samples.n_positions} positions, mass properties and engagement "
                  f"{t_pass:6.2f} s")
    print(f"  process peak resident memory               {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:9.0f} MiB")


def bench_study() -> None:
    """The whole study with ``make -j2``, into a scratch results folder: the certified study
    (the example's criterion) and the fast-criterion study (``--criterion liftoff-restraint``),
    both with continuation (method rays); the schedule step (steps verified) timed apart."""
    import shutil
    import subprocess
    import tempfile

    scratch = Path(tempfile.mkdtemp(prefix="clampopt-study-"))
    cfg = scratch / "pocket_bench.yaml"
    shutil.copy(ROOT / "configs" / "pocket.yaml", cfg)
    bin_dir = Path(sys.executable).parent
    for label, args in (("certified (nonlinear)", []),
                        ("fast criterion (liftoff-restraint)", ["OPTIMIZE_ARGS=--criterion liftoff-restraint"])):
        results = scratch / ("results-" + label.split()[0])
        t0 = time.perf_counter()
        subprocess.run(["make", "-C", str(ROOT), "-j2", "all-passes", f"CONFIG={cfg}", f"RESULTS={results}",
                        "VENV_DEP=", f"BIN={bin_dir}", "SCHEDULE_ARGS=--steps 0", *args], check=True,
                       stdout=subprocess.DEVNULL)
        study = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([str(bin_dir / "clampopt"), "schedule", str(cfg), "--no-plots"], check=True,
                       stdout=subprocess.DEVNULL, env={**__import__("os").environ, "CLAMPOPT_RESULTS_DIR": str(results)})
        steps = time.perf_counter() - t0
        print(f"make -j2 all-passes, 480 passes, {label}: {study:.0f} s; schedule with the verified step "
              f"schedule and constant forces: {steps:.0f} s")
    shutil.rmtree(scratch, ignore_errors=True)


def main() -> None:
    case = load_config(ROOT / "configs" / "pocket.yaml")
    if "--study" in sys.argv:
        bench_study()
        return
    if "--restraint" in sys.argv:
        bench_restraint()
        return
    if "--chatter" in sys.argv:
        bench_chatter(case)
        return
    if "--toolpath" in sys.argv:
        bench_toolpath(case)
        return
    if "--robust" in sys.argv:
        bench_robust()
        return
    bench_static(case)
    bench_modal(case)
    bench_simulate(case)
    bench_stability_and_optimize(case)
    bench_restraint()
    bench_chatter(case)
    bench_chatter_check(case)
    bench_nonlinear(case)
    bench_toolpath(case)
    print("(the 480-pass studies: `make bench-study`, about 10 minutes)")


if __name__ == "__main__":
    main()
