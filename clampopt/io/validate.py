"""Configuration errors and the physical checks done after the schema has parsed a file.

Type and range errors come from pydantic (:mod:`clampopt.io.schema`) and are translated by
:func:`from_validation_error`; :func:`physical_issues` checks what types cannot: contacts on
the surface with inward normals, element references, the pocket inside the block and open
to the top, deterministic location (3-2-1), the tool path. Both are reported as one
:class:`ConfigError` whose every line names the field path, the value given and what is
allowed.
"""

from __future__ import annotations

import numpy as np
from pydantic import ValidationError

from clampopt.io.build import SURFACE_TOLERANCE_M, box_m, contact_normal, position_m
from clampopt.io.consistency import process_issues
from clampopt.io.issues import MAX_SHOWN_CHARS, ConfigError, ConfigIssue  # noqa: F401 (re-exported)
from clampopt.io.schema import ConfigSpec
from clampopt.model.fixture import describe_twist, free_motions
from clampopt.model.geometry import surface_distance_m
from clampopt.registry import WORKPIECE_MODELS

SURFACE_TOLERANCE_MM = SURFACE_TOLERANCE_M * 1e3


def _loc_to_path(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def from_validation_error(source: str, err: ValidationError) -> ConfigError:
    """pydantic's errors as :class:`ConfigIssue` lines."""
    issues = []
    for e in err.errors():
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown field (check the spelling; every field name carries its unit)"
        elif e["type"] == "missing":
            msg = "required field is missing"
        elif e["type"] == "literal_error" and e["loc"] and e["loc"][-1] == "milling":
            msg = "use down or up, or the machinist's climb (= down) or conventional (= up)"
        issues.append(ConfigIssue(_loc_to_path(e["loc"]), e.get("input"), msg))
    return ConfigError(source, issues)


def _mm_list(values_m) -> list[float]:
    """Metres as a list of plain floats in mm (``[-60.0, ...]``, not numpy 2's ``np.float64(-60.0)``)."""
    return [round(v * 1e3, 6) for v in np.asarray(values_m, float).tolist()]


def _geometry_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """Pocket inside the block and open to its top face; tool and path consistent."""
    issues: list[ConfigIssue] = []
    if cfg.tool_path is None:
        return _gcode_issues(cfg)
    block, pocket = box_m(cfg.workpiece.block), box_m(cfg.tool_path.pocket)
    if not (np.all(pocket.lower_m >= block.lower_m - 1e-12) and np.all(pocket.upper_m <= block.upper_m + 1e-12)):
        issues.append(ConfigIssue("tool_path.pocket", {"lower_mm": list(cfg.tool_path.pocket.lower_mm),
                                                       "upper_mm": list(cfg.tool_path.pocket.upper_mm)},
                                  f"the pocket must lie inside the block {list(cfg.workpiece.block.lower_mm)}.."
                                  f"{list(cfg.workpiece.block.upper_mm)} mm"))
    elif abs(pocket.upper_m[2] - block.upper_m[2]) > 1e-9:
        issues.append(ConfigIssue("tool_path.pocket.upper_mm", list(cfg.tool_path.pocket.upper_mm),
                                  "the pocket is milled from the top face: its top must be at "
                                  f"z = {block.upper_m[2] * 1e3:g} mm"))
    if cfg.tool_path.stripe_direction[1] == cfg.tool_path.pass_direction[1]:
        issues.append(ConfigIssue("tool_path.stripe_direction", cfg.tool_path.stripe_direction,
                                  f"must be perpendicular to pass_direction {cfg.tool_path.pass_direction}"))
    if cfg.cutting.radial_depth_mm > cfg.tool.diameter_mm:
        issues.append(ConfigIssue("cutting.radial_depth_mm", cfg.cutting.radial_depth_mm,
                                  f"must not exceed the tool diameter {cfg.tool.diameter_mm} mm"))
    if cfg.tool.runout_mm is not None and len(cfg.tool.runout_mm) != cfg.tool.flutes:
        issues.append(ConfigIssue("tool.runout_mm", cfg.tool.runout_mm, f"one value per flute ({cfg.tool.flutes})"))
    return issues


def _gcode_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """A G-code tool path: one runout value per flute."""
    issues = []
    if cfg.tool.runout_mm is not None and len(cfg.tool.runout_mm) != cfg.tool.flutes:
        issues.append(ConfigIssue("tool.runout_mm", cfg.tool.runout_mm, f"one value per flute ({cfg.tool.flutes})"))
    return issues


def _on_removed_material(pocket, p, face_axis: int) -> bool:
    """A point of the block's surface (on the face normal to ``face_axis``) is on removed
    material when it lies strictly inside the pocket's footprint on that face and within the
    pocket's extent along the face normal (a point on the pocket's rim keeps its material)."""
    lo, hi = pocket.lower_m, pocket.upper_m
    for k in range(3):
        if k == face_axis:
            if not lo[k] - SURFACE_TOLERANCE_M <= p[k] <= hi[k] + SURFACE_TOLERANCE_M:
                return False
        elif not lo[k] + 1e-9 < p[k] < hi[k] - 1e-9:
            return False
    return True


def _contact_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """Each contact: unique name, known element, on the surface, not on removed material,
    with an inward normal that is the normal of its face."""
    issues: list[ConfigIssue] = []
    block = box_m(cfg.workpiece.block)
    # the material a program removes is known once it is read: contacts on it are not checked here
    pocket = box_m(cfg.tool_path.pocket) if cfg.tool_path is not None else None
    fx = cfg.fixture
    names = [c.name for c in fx.contacts]
    for i, c in enumerate(fx.contacts):
        path = f"fixture.contacts[{i}]"
        if names.count(c.name) > 1:
            issues.append(ConfigIssue(f"{path}.name", c.name, "contact names must be unique"))
        if c.element not in fx.elements:
            issues.append(ConfigIssue(f"{path}.element", c.element, f"must be one of {sorted(fx.elements)}"))
        p = position_m(c)
        dist, axis, side = surface_distance_m(block, p)
        if dist > SURFACE_TOLERANCE_M:
            face = f"{'xyz'[axis]} = {(block.upper_m if side > 0 else block.lower_m)[axis] * 1e3:g} mm"
            issues.append(ConfigIssue(f"{path}.position_mm", list(c.position_mm),
                                      f"must lie on the workpiece surface within {SURFACE_TOLERANCE_MM:g} mm; "
                                      f"it is {dist * 1e3:.4g} mm from the nearest face ({face})"))
            continue
        if pocket is not None and _on_removed_material(pocket, p, axis):
            issues.append(ConfigIssue(f"{path}.position_mm", list(c.position_mm),
                                      "lies on material the tool path removes (inside the pocket "
                                      f"{_mm_list(pocket.lower_m)} to "
                                      f"{_mm_list(pocket.upper_m)} mm): the element "
                                      "would lose its support; place it outside the pocket"))
            continue
        n, why = contact_normal(c, block)
        if n is None:
            issues.append(ConfigIssue(f"{path}.normal", c.normal, why))
            continue
        probe = p + n * 1e-4  # inward: a little along n from the point enters the solid
        if not block.contains(probe, tol_m=0.0) or (pocket is not None and pocket.contains(probe, tol_m=-1e-12)):
            issues.append(ConfigIssue(f"{path}.normal", list(c.normal) if c.normal else None,
                                      "must point into the workpiece (the direction the element pushes)"))
        if c.normal is not None:
            face_n = np.zeros(3)
            face_n[axis] = -side
            if np.dot(n, face_n) < 1 - 1e-6:
                issues.append(ConfigIssue(f"{path}.normal", list(c.normal), f"must be the inward face normal "
                                          f"{face_n.tolist()} of the face the contact lies on"))
    n_clamps = sum(c.kind == "clamp" for c in fx.contacts)
    if len(fx.clamp_forces_n) != n_clamps:
        issues.append(ConfigIssue("fixture.clamp_forces_n", fx.clamp_forces_n,
                                  f"one force per clamp ({n_clamps} clamps in fixture.contacts)"))
    if any(f <= 0 for f in fx.clamp_forces_n):
        issues.append(ConfigIssue("fixture.clamp_forces_n", fx.clamp_forces_n, "clamp forces must be positive (N)"))
    return issues


def _location_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """Deterministic location: locator normal wrenches of rank 6 (the 3-2-1 principle)."""
    block = box_m(cfg.workpiece.block)
    loc = [c for c in cfg.fixture.contacts if c.kind == "locator"]
    scale = float(np.max(block.size_m))
    centre = (block.lower_m + block.upper_m) / 2
    if loc:
        pos = np.array([position_m(c) for c in loc])
        nor = np.array([contact_normal(c, block)[0] for c in loc])
        free = free_motions(pos, nor, centre, scale)
    else:
        free = np.eye(6)
    if not len(free):
        return []
    what = "; ".join(describe_twist(t, centre, scale) for t in free)
    return [ConfigIssue("fixture.contacts", f"{len(loc)} locators",
                        f"the locators do not locate the workpiece deterministically (normal wrenches of rank "
                        f"{6 - len(free)}, need 6, the 3-2-1 principle); left free: {what}")]


def _uncertainty_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """A per-clamp ``uncertainty.clamp_force_accuracy`` has one entry a clamp."""
    u = cfg.uncertainty
    if u is None or not isinstance(u.clamp_force_accuracy, list):
        return []
    n_clamps = sum(c.kind == "clamp" for c in cfg.fixture.contacts)
    if len(u.clamp_force_accuracy) in (1, n_clamps):
        return []
    return [ConfigIssue("uncertainty.clamp_force_accuracy", u.clamp_force_accuracy,
                        f"one accuracy for all clamps or one per clamp ({n_clamps} clamps in fixture.contacts)")]


def physical_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """Checks beyond types: geometry, element references, location, tool path."""
    issues = _geometry_issues(cfg) + _contact_issues(cfg) + _uncertainty_issues(cfg)
    if not issues:
        issues += _location_issues(cfg)
    # tool path produces at least one pass (BoxSpec already forbids an empty pocket; the
    # level and stripe counts are at least 1 for any non-empty box)
    if cfg.tool_path is None:
        return issues
    if cfg.tool_path.depth_per_level_mm <= 0 or cfg.tool_path.radial_step_mm <= 0:
        issues.append(ConfigIssue("tool_path", "no pass", "the tool path must produce at least one pass"))
    return issues + process_issues(cfg)  # axial depth vs level, radial step vs cutter
