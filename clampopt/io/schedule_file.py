"""The schedule's files: ``schedule.h5`` (``/schedule``: the passes' answers, the step schedule,
the constant forces and the verifications, reused by the next ``schedule`` run) and
``schedule.csv`` (the shop floor's table), in the layout of :mod:`clampopt.io.results`."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from clampopt.io.atomic import atomic_path
from clampopt.io.results import put, result_file


def write_schedule(path, case, rows, run=None) -> None:
    """``schedule.h5``: the clamping schedule of every pass (rows: dicts from pass files);
    with ``run`` (a ScheduleRun with steps) also ``/schedule/steps``, ``/schedule/constant``
    and ``/schedule/checks`` (every verification made, reused by the next run)."""
    with result_file(path, case, "schedule", 0) as f:
        g = f.create_group("schedule")
        put(g, "pass_index", [r["pass_index"] for r in rows], "1")
        put(g, "level", [r["level"] for r in rows], "1")
        put(g, "clamp_forces_n", np.array([r["clamp_forces_n"] for r in rows]), "N")
        put(g, "norm_n", [r["norm_n"] for r in rows], "N")
        put(g, "stable", np.array([r["stable"] for r in rows], bool), "")
        put(g, "limiting_contact", [r["limiting_contact"] for r in rows], "")
        put(g, "limiting_check", [r["limiting_check"] for r in rows], "")
        put(g, "evaluations", [r["evaluations"] for r in rows], "1")
        put(g, "chatter_spectral_radius", [r.get("chatter_spectral_radius", np.nan) for r in rows], "1",
            "largest monodromy spectral radius at each pass's answer (>= 1: chatters; nan: not evaluated)")
        put(g, "chatter_depth_ratio", [r.get("chatter_depth_ratio", np.nan) for r in rows], "1",
            "a_p / a_lim at each pass's answer (the chatter margin in depth)")
        put(g, "clamp_names", list(case.fixture.clamp_names), "")
        put(g, "method", rows[0]["method"] if rows else "", "")
        put(g, "criterion", rows[0]["criterion"] if rows else "", "", "criterion of the first pass")
        put(g, "pass_criterion", [r["criterion"] for r in rows], "", "criterion of every pass's answer")
        put(g, "pass_method", [r["method"] for r in rows], "", "search of every pass's answer")
        put(g, "pass_input_digest", [r.get("input_digest", "") for r in rows], "",
            "input digest of every pass's result (configuration, options, result schema)")
        for key in ("clamp_lower_bound_n", "clamp_upper_bound_n"):
            if rows and key in rows[0]:
                put(g, key, rows[0][key], "N", "per-clamp bound the first pass was searched in")
        if run is not None and run.steps is not None:
            _write_segments(g.create_group("steps"), run.steps, run.safety_factor, case,
                            "step schedule: at most --steps force settings, each verified at every pass it covers")
            _write_segments(g.create_group("constant"), [run.constant], run.safety_factor, case,
                            "constant forces for every pass, verified at every pass")
            put(g, "step_clamp_forces_n", run.step_forces_n(), "N", "(n_pass, n_clamps) the step schedule per pass")
            c = g.create_group("checks")
            c.attrs["description"] = "every verification of the step schedule and the constant forces"
            keys = sorted(run.checks)
            put(c, "pass_index", [k[0] for k in keys], "1")
            put(c, "pass_input_digest", [k[1] for k in keys], "")
            put(c, "clamp_forces_n", np.array([k[2] for k in keys], float).reshape(len(keys), -1), "N")
            put(c, "holds", np.array([run.checks[k] for k in keys], bool), "",
                "the criterion of the passes' answers holds (stability at these forces)")


def _write_segments(g, segments, safety_factor, case, description) -> None:
    g.attrs["description"] = description
    fx = case.fixture
    forces = np.array([seg.clamp_forces_n for seg in segments])
    put(g, "first_pass", [seg.first_pass for seg in segments], "1")
    put(g, "last_pass", [seg.last_pass for seg in segments], "1")
    put(g, "clamp_forces_n", forces, "N", "(n_steps, n_clamps) forces set for the step")
    put(g, "max_of_answers_n", np.array([seg.max_of_answers_n for seg in segments]), "N",
        "componentwise maximum of the passes' answers")
    put(g, "norm_n", np.linalg.norm(forces, axis=1), "N")
    put(g, "verified", np.array([seg.verified for seg in segments], bool), "",
        "the criterion holds at every pass of the step")
    put(g, "raises", [seg.raises for seg in segments], "1", "times the forces were raised by 5 % to hold")
    put(g, "failing_passes", ",".join(" ".join(map(str, seg.failing_passes)) for seg in segments), "",
        "per step (comma-separated): passes that still fail (not verified)")
    put(g, "safety_factor", float(safety_factor), "1", "on the maximum of the answers")
    if fx.has_piston_area:
        put(g, "clamp_pressure_bar", np.array([fx.supply_pressure_bar(f) for f in forces]), "bar",
            "hydraulic supply pressure (nan: no piston area)")


def read_schedule_checks(path) -> dict:
    """The verifications stored in a schedule.h5 (``{}`` when none or unreadable)."""
    try:
        with h5py.File(path, "r") as f:
            if "schedule/checks" not in f:
                return {}
            c = f["schedule/checks"]
            digests = [d.decode() if isinstance(d, bytes) else str(d) for d in c["pass_input_digest"][()]]
            forces = c["clamp_forces_n"][()]
            return {(int(k), d, tuple(np.asarray(fr, float).round(6))): bool(h)
                    for k, d, fr, h in zip(c["pass_index"][()], digests, forces, c["holds"][()])}
    except (OSError, KeyError):
        return {}


def write_schedule_csv(path, run) -> Path:
    """``schedule.csv``: pass, level, the per-pass answer, the step schedule and the constant
    forces per clamp (N), and the supply pressures (bar) where a piston area is configured."""
    fx = run.case.fixture
    names = list(fx.clamp_names)
    pressure = fx.has_piston_area
    head = (["pass", "level"] + [f"{n}_answer_n" for n in names] + [f"{n}_step_n" for n in names]
            + [f"{n}_constant_n" for n in names] + ["step", "step_verified", "chatter_rho", "chatter_depth_ratio",
                                                    "cutting_force_factor", "clamp_drop_factor", "over_uncertainty_set"])
    if pressure:
        head += [f"{n}_step_bar" for n in names] + [f"{n}_constant_bar" for n in names]
    step_f = run.step_forces_n()
    step_no = np.zeros(len(run.rows), int)
    step_ok = np.zeros(len(run.rows), bool)
    for i, seg in enumerate(run.steps):
        sel = (run.pass_index >= seg.first_pass) & (run.pass_index <= seg.last_pass)
        step_no[sel], step_ok[sel] = i + 1, seg.verified
    const = run.constant.clamp_forces_n
    lines = [",".join(head)]
    for i, r in enumerate(run.rows):
        vals = ([str(r["pass_index"]), str(r["level"])] + [f"{v:.0f}" for v in r["clamp_forces_n"]]
                + [f"{v:.0f}" for v in step_f[i]] + [f"{v:.0f}" for v in const]
                + [str(step_no[i]), str(bool(step_ok[i])), f"{r.get('chatter_spectral_radius', np.nan):.4f}",
                   f"{r.get('chatter_depth_ratio', np.nan):.3f}", f"{r.get('cutting_force_factor', np.nan):.3f}",
                   f"{r.get('clamp_drop_factor', np.nan):.3f}", "" if r.get("robust") is None else str(r["robust"])])
        if pressure:
            vals += ([f"{v:.1f}" for v in fx.supply_pressure_bar(step_f[i])]
                     + [f"{v:.1f}" for v in fx.supply_pressure_bar(const)])
        lines.append(",".join(vals))
    with atomic_path(path) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return Path(path)
