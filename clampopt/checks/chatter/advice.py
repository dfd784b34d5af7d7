"""What to change when the cut chatters (docs/model.md Section 7, check 5): the largest
chatter-free axial depth at the configured spindle speed and the nearest chatter-free spindle
speeds at the configured depth, from the stability lobes of the fixtured workpiece and the
cutter at a pass, and the chatter margin of an answer (depth ratio to the lobe).

Both are evaluated for given clamp forces (``optimize``: the upper bounds, the stiffest
fixture the bounds allow, when no clamp force within them cures the chatter; ``stability``:
the forces checked) and hold for every sampled position that cuts:

* **Depth.** ``a_lim = min_p a_crit(p)`` at the configured speed, found at the position with
  the largest spectral radius first (:func:`clampopt.checks.chatter.critical_depth`), then
  confirmed by the spectral radius at ``a_lim (1 - rtol)`` at every other position; a
  position that fails there gives its own critical depth, and the minimum is taken again.
* **Speeds.** The lobes at the limiting position over ``analysis.lobes_min_rpm`` ..
  ``lobes_max_rpm`` (``lobes_speeds`` speeds): the speeds whose critical depth exceeds the
  configured depth by ``SPEED_MARGIN``, nearest below and above the configured speed, each
  confirmed by the spectral radius at every position that cuts (the next candidate when one
  fails). None found in the range is said, naming the range's settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clampopt.checks.chatter.cases import resolved_min_speed_rpm
from clampopt.checks.chatter.lobes import critical_depth, stability_lobes

#: the lobes' critical depth must exceed the configured depth by this factor at a suggested speed
SPEED_MARGIN = 1.05
#: the depth search's upper limit (m): stable beyond it counts as unlimited
DEPTH_MAX_M = 0.1


@dataclass(frozen=True)
class ChatterAdvice:
    """The chatter-free depth and speeds of one pass at ``clamp_forces_n`` (SI; nan: none found)."""

    clamp_forces_n: np.ndarray
    spindle_speed_rpm: float
    axial_depth_m: float  # the configured (deepest) depth of the pass
    max_depth_m: float  # largest chatter-free depth at the configured speed (inf: none up to DEPTH_MAX_M)
    limiting_position: int  # the position that sets max_depth_m
    speed_below_rpm: float  # nearest chatter-free speed below the configured one (nan: none in the range)
    speed_above_rpm: float  # nearest above (nan: none in the range)
    lobes_range_rpm: tuple[float, float]
    lobes_speeds: int
    intervals: int
    resolved_min_rpm: float  # below this speed the intervals do not resolve the fastest mode

    @property
    def depth_ratio(self) -> float:
        """``a_p / a_lim``: below 1 chatter-free, the chatter margin in depth."""
        return self.axial_depth_m / self.max_depth_m if self.max_depth_m > 0 else math.inf

    def lines(self) -> list[str]:
        """The advice in words (what ``optimize`` and ``stability`` print)."""
        f = ", ".join(f"{v:.0f}" for v in self.clamp_forces_n)
        out = []
        if math.isfinite(self.max_depth_m):
            out.append(f"largest chatter-free axial depth at {self.spindle_speed_rpm:g} rpm: "
                       f"{self.max_depth_m * 1e3:.2f} mm (configured {self.axial_depth_m * 1e3:g} mm; "
                       f"clamp forces [{f}] N)")
        else:
            out.append(f"at {self.spindle_speed_rpm:g} rpm the cut is chatter-free up to {DEPTH_MAX_M * 1e3:g} mm")
        found = [s for s in (self.speed_below_rpm, self.speed_above_rpm) if math.isfinite(s)]
        lo, hi = self.lobes_range_rpm
        if found:
            out.append(f"nearest chatter-free spindle speeds at {self.axial_depth_m * 1e3:g} mm: "
                       + " and ".join(f"{s:.0f} rpm" for s in found)
                       + f" (lobes over analysis.lobes_min_rpm..lobes_max_rpm = {lo:g}..{hi:g} rpm, "
                       f"{self.lobes_speeds} speeds)")
        else:
            out.append(f"no chatter-free spindle speed at {self.axial_depth_m * 1e3:g} mm within "
                       f"analysis.lobes_min_rpm..lobes_max_rpm = {lo:g}..{hi:g} rpm ({self.lobes_speeds} speeds): "
                       "widen the range, or reduce the depth")
        if self.spindle_speed_rpm < self.resolved_min_rpm:
            out.append(f"note: below {self.resolved_min_rpm:.0f} rpm analysis.chatter_intervals = {self.intervals} "
                       "resolve the fastest mode poorly; raise it for these figures")
        return out


def _radius(chatter, dyn, p: int, rpm: float, depth: float) -> float:
    """The spectral radius at ``p`` (or the norm bound where it proves it below 1)."""
    return chatter.radius(dyn, int(p), depth, rpm)[0]


def max_depth(chatter, dyn, rtol: float = 1e-3, known=None) -> tuple[float, int]:
    """(``a_lim``, limiting position) at the configured speed (module docstring); ``known``:
    the exact chatter verdict at these forces, when computed already (its worst position is
    searched first)."""
    rpm = chatter.rpm
    if len(chatter.positions) == 0:
        return math.inf, -1
    first = known if known is not None and np.all(known.exact) else chatter.check(dyn, exact=True)
    order = [first.worst_position] + [int(p) for p in chatter.positions if int(p) != first.worst_position]
    a_lim, at = math.inf, -1
    for p in order:
        if math.isfinite(a_lim) and _radius(chatter, dyn, p, rpm, a_lim * (1 - rtol)) < 1.0:
            continue
        system, cut, _ = chatter.system_at(dyn, p)
        a = critical_depth(system, rpm, cut, chatter.intervals, depth_max_m=DEPTH_MAX_M, rtol=rtol,
                           method=chatter.method_name)
        if a < a_lim:
            a_lim, at = float(a), p
    return a_lim, at


def _holds_everywhere(chatter, dyn, rpm: float) -> bool:
    return all(_radius(chatter, dyn, int(p), rpm, chatter.cuts[int(p)][1]) < 1.0 for p in chatter.positions)


def chatter_advice(case, chatter, dyn, clamp_forces_n, known=None) -> ChatterAdvice:
    """:class:`ChatterAdvice` of a pass (``chatter``: its
    :class:`~clampopt.checks.chatter.deciding.PassChatter`, ``dyn`` the dynamics at ``clamp_forces_n``)."""
    an = case.analysis
    rpm = chatter.rpm
    depth = max((chatter.cuts[int(p)][1] for p in chatter.positions), default=0.0)
    a_lim, at = max_depth(chatter, dyn, known=known)
    lo, hi, n = an.lobes_min_rpm, an.lobes_max_rpm, an.lobes_speeds
    below = above = math.nan
    resolved = 0.0
    if at >= 0:
        system, cut, _ = chatter.system_at(dyn, at)
        resolved = resolved_min_speed_rpm(system, case.cutting.flutes, chatter.intervals)
        speeds = np.linspace(lo, hi, n)
        crit, _ = stability_lobes(system, speeds, cut, chatter.intervals, depth_max_m=DEPTH_MAX_M,
                                  method=chatter.method_name)
        ok = crit > SPEED_MARGIN * depth
        for side, cand in (("below", speeds[ok & (speeds < rpm)][::-1]), ("above", speeds[ok & (speeds > rpm)])):
            for s in cand:
                if _holds_everywhere(chatter, dyn, float(s)):
                    if side == "below":
                        below = float(s)
                    else:
                        above = float(s)
                    break
    return ChatterAdvice(np.asarray(clamp_forces_n, float), float(rpm), float(depth), float(a_lim), int(at),
                         below, above, (float(lo), float(hi)), int(n), int(chatter.intervals), float(resolved))


def dynamics_at(case, setup, clamp_forces_n):
    """The pass dynamics at ``clamp_forces_n`` (statics along the pass first)."""
    from clampopt.checks.stability import uncapped
    from clampopt.model.response import pass_dynamics, static_along_pass

    f = np.asarray(clamp_forces_n, float)
    return pass_dynamics(uncapped(case), setup, f, static_along_pass(setup, f))


def chatter_limit(case, setup, margins, clamp_forces_n, advice_forces_n=None) -> ChatterAdvice | None:
    """The chatter figures of a verdict (``margins`` at ``clamp_forces_n``): when it chatters,
    the full advice (depth and speeds) at ``advice_forces_n`` (default ``clamp_forces_n``;
    ``optimize`` gives the upper bounds); else the chatter-free depth at the forces (speeds not
    searched: nan). None when chatter was not evaluated or the statics have no solution."""
    from clampopt.checks.chatter.deciding import PassChatter
    from clampopt.model.statics import StaticInfeasibleError

    if margins.chatter_stable is None or not margins.statically_feasible:
        return None
    chatter = PassChatter(case, setup)
    try:
        if margins.chatter_stable is False:
            f = np.asarray(clamp_forces_n if advice_forces_n is None else advice_forces_n, float)
            return chatter_advice(case, chatter, dynamics_at(case, setup, f), f)
        f = np.asarray(clamp_forces_n, float)
        a_lim, at = max_depth(chatter, dynamics_at(case, setup, f), known=margins.chatter)
    except StaticInfeasibleError:
        return None
    an = case.analysis
    depth = max((chatter.cuts[int(p)][1] for p in chatter.positions), default=0.0)
    return ChatterAdvice(f, float(chatter.rpm), float(depth), float(a_lim), int(at), math.nan, math.nan,
                         (an.lobes_min_rpm, an.lobes_max_rpm), an.lobes_speeds, an.chatter_intervals, math.nan)
