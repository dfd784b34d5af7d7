"""A clamping schedule the shop floor can set (docs/model.md Section 8.6): a step schedule
with at most K force settings, and the constant forces that hold for every pass.

* **Steps.** The passes are cut into at most ``K`` consecutive segments; a segment's forces
  start from the componentwise maximum of its passes' answers (times a safety factor),
  rounded up to whole newtons. The cut minimises the clamping a job applies,
  ``sum over segments of (passes in it) x ||F_segment||``, by dynamic programming
  (:func:`plan_segments`). Segment boundaries fall on level boundaries (a change of
  depth, where the machine pauses anyway) while ``K`` does not exceed the number of levels,
  else anywhere.
* **Verification.** The criteria are not monotone in the forces (more force on one clamp
  can unload a locator), so the maximum of answers that each hold is not assumed to hold:
  every segment's forces are checked under the criterion in force at every pass the
  segment covers (:func:`verify`); where a pass fails, the next setting of
  :func:`setting_candidates` is tried (a branch's own maximum, when the segment's answers lie
  on two branches), and when none is left the forces are raised by ``RAISE_FACTOR`` and all
  its passes checked again, up to the per-clamp upper bounds. A segment that still fails is
  reported as not verified, with its failing passes.
* **Constant forces**: the same with one segment over every pass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

RAISE_FACTOR = 1.05
"""Raise of a segment's forces after a failing pass (then every pass of it is checked again)."""
MAX_RAISES = 20
"""Raises at most (1.05^20 = 2.65); the per-clamp upper bounds may stop it earlier."""


@dataclass
class Segment:
    """Passes ``first_pass..last_pass`` (inclusive) set to ``clamp_forces_n``."""

    first_pass: int
    last_pass: int
    clamp_forces_n: np.ndarray
    max_of_answers_n: np.ndarray  # componentwise maximum of the passes' answers
    verified: bool = False
    raises: int = 0  # times the forces were raised by RAISE_FACTOR
    candidates: list = field(default_factory=list, repr=False)  # further settings to try before raising
    failing_passes: list[int] = field(default_factory=list)  # after the last raise (not verified)
    checked_at_forces: set = field(default_factory=set, repr=False)  # passes that hold at the current forces

    @property
    def passes(self) -> range:
        return range(self.first_pass, self.last_pass + 1)

    @property
    def norm_n(self) -> float:
        return float(np.linalg.norm(self.clamp_forces_n))


def _block_starts(level: np.ndarray, max_steps: int) -> np.ndarray:
    """Indices where a segment may start: level starts while ``max_steps`` <= levels, else every pass."""
    starts = np.flatnonzero(np.r_[True, level[1:] != level[:-1]])
    return starts if max_steps <= len(starts) else np.arange(len(level))


def plan_segments(forces_n: np.ndarray, level: np.ndarray, max_steps: int) -> list[tuple[int, int]]:
    """At most ``max_steps`` consecutive segments ``(i0, i1)`` (row indices, ``i1`` exclusive)
    minimising ``sum (i1 - i0) ||max_{i0 <= i < i1} F_i||`` (module docstring)."""
    f = np.asarray(forces_n, float)
    n = len(f)
    if max_steps < 1:
        raise ValueError(f"the step schedule needs at least one step (given {max_steps})")
    starts = _block_starts(np.asarray(level), max_steps)
    bounds = np.r_[starts, n]
    m = len(starts)
    # cost[a, b]: segment from block a to block b (exclusive), a < b
    cost = np.full((m + 1, m + 1), np.inf)
    for a in range(m):
        running = np.zeros(f.shape[1])
        for b in range(a + 1, m + 1):
            running = np.maximum(running, f[bounds[b - 1]:bounds[b]].max(axis=0))
            cost[a, b] = (bounds[b] - bounds[a]) * np.linalg.norm(running)
    k_max = min(max_steps, m)
    best = np.full((k_max + 1, m + 1), np.inf)  # best[k, b]: blocks 0..b in k segments
    arg = np.zeros((k_max + 1, m + 1), int)
    best[0, 0] = 0.0
    for k in range(1, k_max + 1):
        for b in range(1, m + 1):
            c = best[k - 1, :b] + cost[:b, b]
            a = int(np.argmin(c))
            best[k, b], arg[k, b] = c[a], a
    k = int(np.argmin(best[1:, m])) + 1  # fewer segments when they cost no more
    out, b = [], m
    while k > 0:
        a = arg[k, b]
        out.append((int(bounds[a]), int(bounds[b])))
        b, k = a, k - 1
    return out[::-1]


def segments_of(pass_index, forces_n, level, max_steps: int, safety_factor: float = 1.0) -> list[Segment]:
    """The step schedule before verification: each segment at ``safety_factor`` times the
    maximum of its passes' answers, rounded up to whole newtons."""
    p, f = np.asarray(pass_index), np.asarray(forces_n, float)
    out: list[Segment] = []
    for i0, i1 in plan_segments(f, level, max_steps):
        top = f[i0:i1].max(axis=0)
        if out and np.array_equal(out[-1].max_of_answers_n, top):  # the same setting: one step
            i0 = int(np.flatnonzero(p == out[-1].first_pass)[0])
            out.pop()
        cands = [np.ceil(np.round(safety_factor * c, 6)) for c in setting_candidates(f[i0:i1])]
        out.append(Segment(int(p[i0]), int(p[i1 - 1]), cands[0], top, candidates=cands[1:]))
    return out


def setting_candidates(answers_n: np.ndarray) -> list[np.ndarray]:
    """Settings to try for a segment, in this order: the componentwise maximum of its
    answers, then, when the answers lie on several branches (the clamp that carries the
    most differs), the maximum over each branch's answers by increasing norm. Mixing the
    branches' maxima (both clamps high) can fail where either branch's own maximum holds:
    the criteria are not monotone in the forces."""
    a = np.asarray(answers_n, float)
    out = [a.max(axis=0)]
    branch = np.argmax(a, axis=1)
    if len(set(branch.tolist())) > 1:
        per = [a[branch == b].max(axis=0) for b in sorted(set(branch.tolist()))]
        out += sorted(per, key=lambda v: float(np.linalg.norm(v)))
    return out


Holds = Callable[[list[tuple[int, np.ndarray]]], list[bool]]
"""``holds([(pass, forces), ...]) -> [bool, ...]``: the criterion at each pass (may run in parallel)."""


def verify(segments: Iterable[Segment], holds: Holds, upper_n: np.ndarray,
           progress: Callable[[str], None] | None = None) -> list[Segment]:
    """Check every segment at every pass it covers; raise the failing ones (module docstring).

    Each round, a segment whose forces were just raised is checked first at the passes that
    failed before (a failure there raises it again at once); only when those hold are all its
    other passes checked. All pending checks of a round go to ``holds`` in one call."""
    segs = list(segments)
    upper = np.asarray(upper_n, float)
    todo = {s: list(seg.passes) for s, seg in enumerate(segs)}  # passes to check this round
    for _round in range(2 * MAX_RAISES + 8):
        if not todo:
            break
        order = sorted(todo)
        tasks = [(k, segs[s].clamp_forces_n) for s in order for k in todo[s]]
        ok = iter(holds(tasks))
        nxt: dict[int, list[int]] = {}
        for s in order:
            seg = segs[s]
            checked = todo[s]
            failing = [k for k in checked if not next(ok)]
            if not failing:
                rest = [k for k in seg.passes if k not in checked and k not in seg.checked_at_forces]
                seg.checked_at_forces.update(checked)
                if rest:
                    nxt[s] = rest
                else:
                    seg.verified, seg.failing_passes = True, []
                continue
            seg.failing_passes = failing
            if seg.candidates:  # another setting (a branch's maximum) before raising
                seg.clamp_forces_n = seg.candidates.pop(0)
                seg.checked_at_forces = set()
                if progress:
                    progress(f"passes {seg.first_pass}-{seg.last_pass}: fails at pass {failing[0]}; trying "
                             f"[{', '.join(f'{v:.0f}' for v in seg.clamp_forces_n)}] N (one branch's maximum)")
                nxt[s] = list(seg.passes)
                continue
            raised = np.minimum(np.ceil(seg.clamp_forces_n * RAISE_FACTOR), upper)
            if np.all(raised <= seg.clamp_forces_n) or seg.raises >= MAX_RAISES:
                continue  # at the upper bounds: cannot raise further (not verified)
            if progress:
                progress(f"passes {seg.first_pass}-{seg.last_pass}: fails at pass {failing[0]} "
                         f"({len(failing)} of {len(checked)} checked); forces raised by {RAISE_FACTOR:g}")
            seg.clamp_forces_n, seg.raises = raised, seg.raises + 1
            seg.checked_at_forces = set()
            nxt[s] = failing
        todo = nxt
    return segs


def forces_per_pass(segments: list[Segment], pass_index) -> np.ndarray:
    """(n_pass, n_clamps): the segment's forces at each pass."""
    p = np.asarray(pass_index)
    out = np.full((len(p), len(segments[0].clamp_forces_n)), np.nan)
    for seg in segments:
        out[(p >= seg.first_pass) & (p <= seg.last_pass)] = seg.clamp_forces_n
    return out
