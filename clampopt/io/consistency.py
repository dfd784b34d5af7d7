"""Process inputs that must agree with each other (docs/model.md Sections 5 and 10): the
axial depth of cut against the depth of each level, the radial step against the cutter
diameter and the radial depth of cut.

Errors (:func:`process_issues`, reported with the other physical checks of
:mod:`clampopt.io.validate`) are where the tool path cannot be cut as described: an axial
depth of cut below the depth per level leaves the lower part of every level uncut, a radial
step wider than the cutter leaves ribs between the stripes. Warnings
(:func:`process_warnings`, printed by the CLI on stderr) are where it can be cut but the
model's cutting force does not describe the cut: an axial depth above the depth per level
(the model engages the full axial depth, the level holds less material), a radial step
different from the radial depth of cut (the force is computed at the radial depth).
"""

from __future__ import annotations

from clampopt.io.issues import ConfigIssue
from clampopt.io.schema import ConfigSpec

REL_TOL = 1e-9


def process_issues(cfg: ConfigSpec) -> list:
    """:class:`~clampopt.io.issues.ConfigIssue` lines for tool paths that cannot be cut."""
    c, tp, d = cfg.cutting, cfg.tool_path, cfg.tool.diameter_mm
    issues = []
    if tp is None:
        return issues
    if c.axial_depth_mm < tp.depth_per_level_mm * (1 - REL_TOL):
        issues.append(ConfigIssue("cutting.axial_depth_mm", c.axial_depth_mm,
                                  f"below tool_path.depth_per_level_mm = {tp.depth_per_level_mm:g}: one pass per "
                                  "stripe cannot remove a level; make them equal (or more levels)"))
    if tp.radial_step_mm > d * (1 + REL_TOL):
        issues.append(ConfigIssue("tool_path.radial_step_mm", tp.radial_step_mm,
                                  f"wider than the cutter (tool.diameter_mm = {d:g}): the stripes leave ribs "
                                  "between them; at most the diameter"))
    return issues


def process_warnings(cfg: ConfigSpec) -> list[str]:
    """Messages for inputs that can be cut but are unusual for the model."""
    c, tp = cfg.cutting, cfg.tool_path
    out = []
    if tp is None:
        return out
    if c.axial_depth_mm > tp.depth_per_level_mm * (1 + REL_TOL):
        out.append(f"cutting.axial_depth_mm = {c.axial_depth_mm:g} is above tool_path.depth_per_level_mm = "
                   f"{tp.depth_per_level_mm:g}: the cutting force engages the full axial depth while each level "
                   "holds less material")
    if abs(c.radial_depth_mm - tp.radial_step_mm) > REL_TOL * tp.radial_step_mm:
        out.append(f"cutting.radial_depth_mm = {c.radial_depth_mm:g} differs from tool_path.radial_step_mm = "
                   f"{tp.radial_step_mm:g}: the force is computed at the radial depth, the stripes are the step apart")
    return out
