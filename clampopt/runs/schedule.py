"""``schedule``: the clamping schedule of a study, collected from every pass's ``optimize.h5``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clampopt.io import plots, results
from clampopt.model.case import Case
from clampopt.runs._common import headline, plot_base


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
    """One row per pass: the optimum read back from its result file."""

    case: Case
    rows: list[dict]  # results.read_pass_summary rows, with 'level'
    results_dir: Path | None = None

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
        level = (self.pass_index - 1) // tp.n_stripes + 1
        forces = self.clamp_forces_n
        present = sorted(set(level.tolist()))
        chosen = sorted({present[0], present[len(present) // 2], present[-1]}) if present else []
        if chosen and present[0] == 1 and present[-1] == tp.n_levels:  # the whole study: as before
            chosen = sorted({1, max(tp.n_levels // 2, 1), tp.n_levels} & set(present))
        return {lv: forces[level == lv].mean(axis=0) for lv in chosen}

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.study_dir(self.case, results_dir or self.results_dir) / "schedule.h5"

    def write(self, path: str | Path) -> Path:
        results.write_schedule(path, self.case, self.rows)
        return Path(path)

    @property
    def clamp_bounds_n(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Per-clamp lower and upper bounds the passes were searched in (the first pass's
        ``/optimize/clamp_lower_bound_n``, ``clamp_upper_bound_n``; ``None`` when absent)."""
        return self.rows[0].get("clamp_lower_bound_n"), self.rows[0].get("clamp_upper_bound_n")

    def plot(self, path: str | Path, extra: tuple = ()) -> list[Path]:
        """``schedule.png``: clamp forces and ``‖F_c‖`` against pass, the optimiser's bounds
        and the level boundaries marked; ``extra``: further :class:`clampopt.io.plots.Series`
        (a step schedule, constant forces)."""
        case, first = self.case, self.rows[0]
        out = plot_base(path, "schedule.h5").with_suffix(".png")
        lower, upper = self.clamp_bounds_n
        return [plots.schedule(out, self.pass_index, self.clamp_forces_n, case.fixture.clamp_names,
                               case.workpiece.tool_path.n_stripes, self.stable, lower, upper, extra,
                               headline(case, None, f"minimum clamp forces pass by pass ({first['method']}, "
                                                    f"{first['criterion']} criterion)"))]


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
