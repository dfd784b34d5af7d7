"""``schedule``: the clamping schedule of a study, collected from every pass's ``optimize.h5``."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from clampopt.io import plots, results, schedule_file
from clampopt.model.case import Case
from clampopt.runs._common import OptionError, headline, plot_base
from clampopt.study import steps as steps_mod


def ranges_text(passes) -> str:
    """[1, 2, 3, 7, 9, 10] -> '1-3, 7, 9-10'."""
    out, ps = [], sorted(passes)
    i = 0
    while i < len(ps):
        j = i
        while j + 1 < len(ps) and ps[j + 1] == ps[j] + 1:
            j += 1
        out.append(f"{ps[i]}" if i == j else f"{ps[i]}-{ps[j]}")
        i = j + 1
    return ", ".join(out)


def compact_ranges(passes) -> list[str]:
    """[1, 2, 3, 7] -> ['1-3', '7'] (one ``--pass`` argument each)."""
    return ranges_text(passes).split(", ") if passes else []


class MissingPassesError(LookupError):
    """Some passes of the requested range have no ``optimize.h5`` yet."""

    def __init__(self, missing: list[int], n_passes: int):
        self.missing, self.n_passes = missing, n_passes
        super().__init__(f"{len(missing)} of {n_passes} passes have no result yet: pass {ranges_text(missing)}")


class MixedInputsError(ValueError):
    """The pass results were computed from different inputs (input digests differ), or from
    another configuration than the one given. ``groups``: (what differs, passes)."""

    def __init__(self, groups: list[tuple[str, list[int]]]):
        self.groups = groups
        lines = [f"  - pass {ranges_text(ps)}: {what}" for what, ps in groups]
        super().__init__("the pass results were not all computed from the same inputs:\n" + "\n".join(lines))


@dataclass(frozen=True)
class ScheduleRun:
    """One row per pass: the optimum read back from its result file; with ``steps`` the step
    schedule and the constant forces, each verified at every pass it covers
    (:mod:`clampopt.study.steps`)."""

    case: Case
    rows: list[dict]  # results.read_pass_summary rows, with 'level'
    results_dir: Path | None = None
    steps: list | None = None  # list[Segment]
    constant: object | None = None  # Segment over every pass
    safety_factor: float = 1.0
    checks: dict | None = None  # (pass, forces) -> holds: every verification made

    @property
    def pass_index(self) -> np.ndarray:
        return np.array([r["pass_index"] for r in self.rows])

    @property
    def clamp_forces_n(self) -> np.ndarray:
        return np.array([r["clamp_forces_n"] for r in self.rows])

    @property
    def stable(self) -> np.ndarray:
        return np.array([r["stable"] for r in self.rows])

    def level_means_n(self) -> dict[int, np.ndarray]:
        """Mean clamp forces (N) of the first, middle and last level of the passes present."""
        tp = self.case.workpiece.tool_path
        level = self.level  # each row's level (tool_path.level_and_stripe: a program's levels too)
        forces = self.clamp_forces_n
        present = sorted(set(level.tolist()))
        chosen = sorted({present[0], present[len(present) // 2], present[-1]}) if present else []
        if chosen and present[0] == 1 and present[-1] == tp.n_levels:  # the whole study: as before
            chosen = sorted({1, (tp.n_levels + 1) // 2, tp.n_levels} & set(present))  # 3 levels: 1, 2, 3
        return {lv: forces[level == lv].mean(axis=0) for lv in chosen}

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.study_dir(self.case, results_dir or self.results_dir) / "schedule.h5"

    @property
    def level(self) -> np.ndarray:
        return np.array([r["level"] for r in self.rows])

    def step_forces_n(self) -> np.ndarray | None:
        """(n_pass, n_clamps): the step schedule's forces at each pass."""
        return None if self.steps is None else steps_mod.forces_per_pass(self.steps, self.pass_index)

    def write(self, path: str | Path) -> Path:
        """``schedule.h5`` and, with a step schedule, ``schedule.csv`` next to it."""
        schedule_file.write_schedule(path, self.case, self.rows, self)
        if self.steps is not None:
            schedule_file.write_schedule_csv(Path(path).with_suffix(".csv"), self)
        return Path(path)

    @property
    def clamp_bounds_n(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Per-clamp lower and upper bounds the passes were searched in (the first pass's
        ``/optimize/clamp_lower_bound_n``, ``clamp_upper_bound_n``; ``None`` when absent)."""
        return self.rows[0].get("clamp_lower_bound_n"), self.rows[0].get("clamp_upper_bound_n")

    def plot(self, path: str | Path, extra: tuple = ()) -> list[Path]:
        """``schedule.png``: clamp forces and ``‖F_c‖`` against pass, the optimiser's bounds,
        the level boundaries, the step schedule and the constant forces (when computed);
        ``extra``: further :class:`clampopt.io.plots.Series`."""
        case, first = self.case, self.rows[0]
        out = plot_base(path, "schedule.h5").with_suffix(".png")
        lower, upper = self.clamp_bounds_n
        series = list(extra)
        if self.steps is not None:
            series.append(plots.Series(f"step schedule ({len(self.steps)} steps)", self.pass_index,
                                       self.step_forces_n(), {"lw": 2.4, "alpha": 0.55}))
            const = np.broadcast_to(self.constant.clamp_forces_n, self.clamp_forces_n.shape)
            series.append(plots.Series("constant forces", self.pass_index, const,
                                       {"lw": 1.2, "ls": "-.", "drawstyle": "default"}))
        return [plots.schedule(out, self.pass_index, self.clamp_forces_n, case.fixture.clamp_names,
                               case.workpiece.tool_path.n_stripes, self.stable, lower, upper, tuple(series),
                               headline(case, None, f"minimum clamp forces pass by pass ({first['method']}, "
                                                    f"{first['criterion']} criterion)"))]


def default_steps(case: Case, passes: list[int]) -> int:
    """One step per level of the passes given (``--steps`` default)."""
    tp = case.workpiece.tool_path
    return len({tp.level_and_stripe(k)[0] for k in passes})


def shop_floor_schedule(run: ScheduleRun, max_steps: int, safety_factor: float = 1.0, workers: int = 1,
                        cache: dict | None = None, progress=None) -> ScheduleRun:
    """``run`` with the step schedule of at most ``max_steps`` steps and the constant forces,
    each verified under the criterion of the passes' answers at every pass it covers
    (:mod:`clampopt.study.steps`). ``cache``: earlier verifications ``{(pass, digest,
    forces): holds}`` (a previous schedule.h5 of the same passes); ``workers``: processes."""
    if not 0.5 <= safety_factor <= 10:
        raise OptionError(f"--safety-factor {safety_factor:g}: allowed 0.5 to 10")
    if max_steps < 1:
        raise OptionError(f"--steps {max_steps}: at least 1")
    criterion = run.rows[0]["criterion"]
    digest = {r["pass_index"]: r.get("input_digest", "") for r in run.rows}
    checks = dict(cache or {})
    upper = run.clamp_bounds_n[1]
    upper = np.full(run.case.fixture.n_clamps, np.inf) if upper is None else upper

    def holds(tasks):
        keys = [(int(k), digest[int(k)], tuple(np.asarray(f, float).round(6))) for k, f in tasks]
        todo = [(k, np.asarray(f, float)) for (k, f), key in zip(tasks, keys) if key not in checks]
        for (k, f), ok in zip(todo, _check_passes(run.case, criterion, todo, workers)):
            checks[(int(k), digest[int(k)], tuple(f.round(6)))] = ok
        return [checks[key] for key in keys]

    segs = steps_mod.segments_of(run.pass_index, run.clamp_forces_n, run.level, max_steps, safety_factor)
    const = steps_mod.segments_of(run.pass_index, run.clamp_forces_n, run.level, 1, safety_factor)
    verified = steps_mod.verify(segs + const, holds, upper, progress)
    return replace(run, steps=verified[:-1], constant=verified[-1], safety_factor=safety_factor, checks=checks)


_CHECK_CASE: Case | None = None


def _check_one(task) -> bool:
    from clampopt.runs.stability import holds

    k, forces, criterion = task
    return holds(_CHECK_CASE, int(k), forces, criterion)


def _check_passes(case: Case, criterion: str, tasks, workers: int) -> list[bool]:
    """The ``stability`` verdict (:func:`clampopt.runs.stability.holds`, the criterion of the
    answers) at each (pass, forces), in ``workers`` processes."""
    global _CHECK_CASE
    _CHECK_CASE = case
    jobs = [(k, f, criterion) for k, f in tasks]
    if workers <= 1 or len(jobs) < 4:
        return [_check_one(j) for j in jobs]
    import multiprocessing as mp

    with mp.get_context("fork").Pool(workers) as pool:
        return list(pool.map(_check_one, jobs, chunksize=max(1, len(jobs) // (8 * workers))))


def run_schedule(case: Case, results_dir: str | Path | None = None, passes: list[int] | None = None,
                 accept_mixed: bool = False) -> ScheduleRun:
    """Read ``results_dir/<stem>/pass-<k>/optimize.h5`` of ``passes`` (default every pass).

    Raises :class:`MissingPassesError` when some pass has none, :class:`MixedInputsError`
    when their input digests differ or their configuration is not ``case``'s (unless
    ``accept_mixed``)."""
    tp = case.workpiece.tool_path
    passes = list(range(1, tp.n_passes + 1)) if passes is None else list(passes)
    rows, missing, inputs = [], [], {}
    for k in passes:
        p = results.default_path(case, k, "optimize", results_dir)
        if p.exists():
            row = results.read_pass_summary(p)
            row["level"] = tp.level_and_stripe(k)[0]
            inputs[k] = results.read_inputs(p) or {}
            row["input_digest"] = inputs[k].get("input_digest", "")
            rows.append(row)
        else:
            missing.append(k)
    if missing:
        raise MissingPassesError(missing, len(passes))
    if not accept_mixed:
        groups = mixed_groups(case, inputs)
        if groups:
            raise MixedInputsError(groups)
    return ScheduleRun(case, rows, results.results_root(results_dir))


def mixed_groups(case: Case, inputs: dict[int, dict]) -> list[tuple[str, list[int]]]:
    """The passes whose inputs differ from the configuration given or from the most common
    options, each group with what differs; empty when all agree."""
    config_sha = results.input_digest(case, {})["input_config_sha256"]
    by_options: dict[str, list[int]] = {}
    groups: dict[str, list[int]] = {}
    for k, a in inputs.items():
        if a.get("schema_version") != results.SCHEMA_VERSION or not a.get("input_digest"):
            groups.setdefault(f"result schema {a.get('schema_version') or '?'}, not "
                              f"{results.SCHEMA_VERSION} (computed by an older clampopt)", []).append(k)
        elif a["input_config_sha256"] != config_sha:
            groups.setdefault("computed from a different configuration than the one given", []).append(k)
        else:
            by_options.setdefault(a["input_options"], []).append(k)
    if len(by_options) > 1:
        common = max(by_options, key=lambda o: len(by_options[o]))
        ref = json.loads(common)
        for opts, ps in by_options.items():
            if opts != common:
                groups.setdefault(f"options differ from pass {by_options[common][0]}'s: "
                                  f"{_options_diff(ref, json.loads(opts))}", []).extend(ps)
    return sorted(groups.items(), key=lambda g: g[1][0])


def _options_diff(a: dict, b: dict, prefix: str = "") -> str:
    out = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            sub = _options_diff(va, vb, f"{prefix}{key}.")
            if sub:
                out.append(sub)
        elif va != vb:
            out.append(f"{prefix}{key} {vb!r} (not {va!r})")
    return "; ".join(out)
