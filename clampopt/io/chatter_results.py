"""HDF5 datasets of the chatter check (docs/model.md Section 7, check 5): the spectral radius
at the positions checked, the chatter margin of an answer (depth ratio to the lobe), the
advice when the cut chatters, and the regenerative arbiter's time-domain chatter."""

from __future__ import annotations

import math

import h5py
import numpy as np

from clampopt.io.results import put


def write_chatter_check(g: h5py.Group, margins, setup) -> None:
    """``chatter_*`` of ``/stability`` (or of the answer's margins)."""
    put(g, "chatter_decides", bool(getattr(margins, "chatter_decides", True)), "",
        "analysis.chatter: decide (chatter makes a candidate unstable under every criterion) | report")
    if margins.chatter_stable is None:
        return
    put(g, "chatter_spectral_radius", margins.chatter_spectral_radius, "1",
        "largest monodromy spectral radius over the positions that cut (< 1: chatter-free; margin 1 - rho)")
    put(g, "chatter_stable", bool(margins.chatter_stable), "")
    v = margins.chatter
    if v is not None and len(v.positions):
        put(g, "chatter_position_index", v.positions, "1", "sampled positions checked (those that cut)")
        put(g, "chatter_spectral_radius_along_pass", v.spectral_radius, "1",
            "spectral radius at each checked position (the norm bound where only the bound was computed)")
        put(g, "chatter_exact", v.exact, "", "the value is the eigenvalue (else the bound (C1) proving rho < 1)")
        put(g, "chatter_worst_tool_position_m", setup.tool_position_m[v.worst_position], "m")


def write_chatter_limit(g: h5py.Group, advice) -> h5py.Group:
    """``chatter_limit``: the chatter-free depth at the speed (and the speeds at the depth) of a
    pass at the given clamp forces."""
    c = g.create_group("chatter_limit")
    c.attrs["description"] = ("largest chatter-free axial depth at the configured speed and nearest chatter-free "
                              "speeds at the configured depth, every position that cuts (docs/model.md 7, check 5)")
    put(c, "clamp_forces_n", advice.clamp_forces_n, "N", "the clamp forces these figures hold for")
    put(c, "spindle_speed_rpm", advice.spindle_speed_rpm, "rpm")
    put(c, "axial_depth_m", advice.axial_depth_m, "m", "configured (deepest) axial depth of the pass")
    put(c, "max_axial_depth_m", advice.max_depth_m, "m", "largest chatter-free depth at the speed (inf: none below "
        "the search limit)")
    put(c, "depth_ratio", advice.depth_ratio, "1", "a_p / a_lim: the chatter margin in depth (< 1 chatter-free)")
    put(c, "limiting_position_index", advice.limiting_position, "1")
    put(c, "speed_below_rpm", advice.speed_below_rpm, "rpm", "nearest chatter-free speed below (nan: none in range)")
    put(c, "speed_above_rpm", advice.speed_above_rpm, "rpm", "nearest chatter-free speed above (nan: none in range)")
    put(c, "lobes_range_rpm", np.array(advice.lobes_range_rpm, float), "rpm", "analysis.lobes_min_rpm, lobes_max_rpm")
    put(c, "advice", "; ".join(advice.lines()), "", "in words")
    return c


def write_regeneration(g: h5py.Group, check) -> None:
    """The regenerative arbiter's time-domain chatter at each position of a nonlinear check."""
    if not check.regenerative:
        put(g, "regenerative", False, "", "the arbiter ran on the kinematic force (no regenerative chip)")
        return
    put(g, "regenerative", True, "", "the arbiter ran with the spindle-tool modes and the regenerative chip")
    put(g, "chatters_at", check.chatters_at, "", "time history chatters (growth, or teeth out of the cut)")
    put(g, "growth_per_tooth", check.growth_per_tooth, "1",
        "growth factor of |r(t) - r(t - T)| a tooth period after the transient (nan: decayed to round-off)")
    put(g, "chatter_amplitude_m", check.chatter_amplitude_m, "m",
        "largest |r(t) - r(t - T)| in the last revolution (the limit cycle where it chatters)")
    put(g, "teeth_out_of_cut", np.array([0 if r.regeneration is None else r.regeneration.teeth_out_of_cut
                                         for r in check.results]), "1",
        "tooth-steps thrown out of the cut by vibration after the transient")


def chatter_margin_text(margins, depth_ratio: float = math.nan) -> str:
    """'chatter rho 0.797 (margin 0.203), a_p/a_lim 0.41' for tables and terminal lines."""
    if margins.chatter_stable is None:
        return "chatter not evaluated"
    out = f"chatter rho {margins.chatter_spectral_radius:.3f} (margin {1 - margins.chatter_spectral_radius:.3f})"
    if math.isfinite(depth_ratio):
        out += f", a_p/a_lim {depth_ratio:.2f}"
    return out
