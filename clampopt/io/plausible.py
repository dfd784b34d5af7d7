"""Plausibility of physical quantities, geometry that can be cut, and bounds on the work a
configuration asks for; all checked at load, before any work starts.

:data:`RANGES` is the table of plausible values, in the units of the field names: outside
the *possible* range a value is an error, outside the *usual* range a warning (stderr from the
CLI, :class:`ConfigWarning` for library callers). When a value scaled by a common unit slip
(MPa for GPa, g/cm³ for kg/m³, kN for N, ...) lands in the usual range, the message asks
whether that unit was meant.

:data:`LIMITS` bounds the size of the input (contacts, elements) and the work derived from it
(tool positions per pass, time samples per revolution, the largest array, nonlinear time steps,
finite-element degrees of freedom); exceeding one is an error naming the limit and the setting
that drove it.
"""

from __future__ import annotations

import math
import re
import warnings
from fnmatch import fnmatchcase

import numpy as np

from clampopt.io.issues import ConfigIssue
from clampopt.io.schema import ConfigSpec


class ConfigWarning(UserWarning):
    """An unusual but possible configuration value (the message names field, value, range)."""


# pattern (indices written []), unit, possible (lo, hi), usual (lo, hi), unit slips {factor: unit}
# (value * factor is the value in the field's unit if the slip was made); None: no bound.
RANGES: list[tuple[str, str, tuple, tuple, dict]] = [
    ("workpiece.material.density_kg_per_m3", "kg/m³", (10, 25000), (500, 20000), {1e3: "g/cm³"}),
    ("*youngs_modulus_gpa", "GPa", (0.1, 1300), (1, 1000), {1e-3: "MPa", 1e-9: "Pa"}),
    ("workpiece.material.yield_strength_mpa", "MPa", (1, 10000), (20, 3000),
     {1e3: "GPa", 1e-6: "Pa", 1e-3: "kPa"}),
    ("*poisson_ratio", "1", (None, None), (0.05, 0.49), {1e-2: "a percentage"}),
    ("*friction_coefficient", "1", (None, 5), (None, 1.5), {1e-2: "a percentage"}),
    ("fixture.clamp_forces_n[]", "N", (None, 1e7), (20, 2e5), {1e3: "kN"}),
    ("fixture.min_locator_force_n", "N", (None, 1e6), (None, 1e5), {1e3: "kN"}),
    ("fixture.elements.*_mm", "mm", (1e-3, 1e4), (0.5, 1000), {1e3: "m"}),
    ("fixture.contacts[].surface_radius_mm", "mm", (1e-3, 1e7), (0.5, 1e6), {1e3: "m"}),
    ("fixture.contacts[].workpiece_stiffness_n_per_m*", "N/m", (1, 1e14), (1e5, 1e12), {1e6: "N/µm"}),
    ("fixture.contacts[].position_mm[]", "mm", (-1e5, 1e5), (None, None), {}),
    ("workpiece.block.*_mm[]", "mm", (-1e5, 1e5), (-5000, 5000), {}),
    ("tool_path.pocket.*_mm[]", "mm", (-1e5, 1e5), (-5000, 5000), {}),
    ("tool.diameter_mm", "mm", (0.01, 2000), (0.5, 500), {1e3: "m"}),
    ("tool.runout_mm[]", "mm", (-1, 1), (-0.1, 0.1), {1e-3: "µm"}),
    ("cutting.spindle_speed_rpm", "rpm", (1, 300000), (100, 60000), {}),
    ("cutting.feed_rate_mm_per_s", "mm/s", (1e-3, 1e5), (0.05, 1000), {1 / 60: "mm/min"}),
    ("cutting.axial_depth_mm", "mm", (1e-3, 1e4), (None, 200), {}),
    ("cutting.radial_depth_mm", "mm", (1e-3, 1e4), (None, 200), {}),
    ("cutting_coefficients.*_cutting_n_per_mm2", "N/mm²", (None, 1e5), (None, 2e4), {1e-6: "N/m² (Pa)"}),
    ("cutting_coefficients.*_edge_n_per_mm", "N/mm", (None, 1e5), (None, 1000), {1e-3: "N/m"}),
    ("tool_path.depth_per_level_mm", "mm", (1e-3, 1e4), (None, 200), {}),
    ("gcode.program_zero_mm[]", "mm", (-1e5, 1e5), (-5000, 5000), {}),
    ("gcode.safe_box_mm.*_mm[]", "mm", (-1e5, 1e5), (-10000, 10000), {}),
    ("gcode.resolution_mm", "mm", (1e-3, 100), (0.05, 5), {}),
    ("tool_path.radial_step_mm", "mm", (1e-3, 1e4), (None, 500), {}),
    ("spindle.*.natural_frequency_hz", "Hz", (0.1, 1e6), (20, 20000), {1e3: "kHz"}),
    ("spindle.*.stiffness_n_per_m", "N/m", (100, 1e13), (1e5, 1e11), {1e6: "N/µm"}),
    ("*damping_ratio", "1", (None, None), (None, 0.3), {}),
    ("fixture_damping.rayleigh_alpha_per_s", "1/s", (None, 1e6), (None, 1e4), {}),
    ("fixture_damping.rayleigh_beta_s", "s", (None, 1), (None, 1e-2), {}),
    ("fixture_damping.ratios[].frequency_hz", "Hz", (None, 1e6), (None, 1e5), {}),
    ("optimizer.*_n", "N", (None, 1e8), (None, 1e7), {1e3: "kN"}),
    ("analysis.sample_spacing_mm", "mm", (1e-3, 1e5), (None, None), {}),
    ("analysis.lobes_m*_rpm", "rpm", (1, 300000), (None, None), {}),
    ("analysis.flexible.*_mm", "mm", (1e-2, 1e5), (None, None), {}),
]

MAX_CONTACTS = 64
MAX_ELEMENTS = 64
MAX_SAMPLES_PER_PASS = 2000  # tool positions sampled along one pass
MAX_STEPS_PER_REVOLUTION = 16384  # time samples of one spindle revolution (steps_per_tooth x flutes)
MAX_ARRAY_BYTES = 1 << 29  # 512 MiB: the largest array of a pass evaluation
MAX_NONLINEAR_STEPS = 20_000_000  # time steps of the nonlinear check over a pass
MAX_FE_DOF = 300_000  # degrees of freedom of the finite-element workpiece
MAX_OPTIMIZER_EVALUATIONS = 200_000  # particles x iterations
MAX_MODES = 200  # modes asked of the eigensolver (modal --modes, analysis.flexible.modes)
MAX_TIME_STEPS = 2_000_000  # steps of the time-domain simulation of a pass (simulate --time-domain)
MAX_ZMAP_CELLS = 16_000_000  # cells of a G-code program's in-process workpiece (128 MB of heights)

LIMITS = {name: value for name, value in globals().items() if name.startswith("MAX_")}


def _norm(path: str) -> str:
    return re.sub(r"\[\d+\]", "[]", path)


def _leaves(x, path=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, f"{path}.{k}" if path else str(k))
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            yield from _leaves(v, f"{path}[{i}]")
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield path, x


def _range_text(lo, hi, unit) -> str:
    """'at most 5 GPa'; a dimensionless quantity (unit '1') says so instead of printing '5 1'."""
    if unit == "1":
        return _range_text(lo, hi, "").rstrip() + " (a ratio, no unit)"
    if lo is None:
        return f"at most {hi:g} {unit}"
    if hi is None:
        return f"at least {lo:g} {unit}"
    return f"{lo:g}–{hi:g} {unit}"


def _slip(value, usual, slips) -> str:
    lo, hi = usual
    for factor, unit in slips.items():
        v = value * factor
        if (lo is None or v >= lo) and (hi is None or v <= hi) and v != value:
            return f"; did you give {unit}?"
    return ""


def _outside(value, bounds) -> bool:
    lo, hi = bounds
    return (lo is not None and value < lo) or (hi is not None and value > hi)


def range_issues(cfg: ConfigSpec) -> tuple[list[ConfigIssue], list[ConfigIssue]]:
    """(errors, warnings) of :data:`RANGES` over every number of the configuration."""
    errors, notes = [], []
    for path, value in _leaves(cfg.model_dump()):
        key = _norm(path)
        for pattern, unit, possible, usual, slips in RANGES:
            if not fnmatchcase(key, pattern):
                continue
            if "workpiece_stiffness" in pattern and value <= 0:
                errors.append(ConfigIssue(path, value, f"must be positive ({unit}); omit it for a rigid workpiece"))
            elif _outside(value, possible):
                errors.append(ConfigIssue(path, value, f"expected {_range_text(*possible, unit)}"
                                          f"{_slip(value, usual, slips)}"))
            elif _outside(value, usual):
                notes.append(ConfigIssue(path, value, f"unusual: typically {_range_text(*usual, unit)}"
                                         f"{_slip(value, usual, slips)}"))
            break
    return errors, notes


def geometry_issues(cfg: ConfigSpec) -> tuple[list[ConfigIssue], list[ConfigIssue]]:
    """(errors, warnings): a cut that cannot be made as described, an implausible feed per tooth."""
    errors, notes = [], []
    if cfg.tool_path is None:  # a G-code program: its geometry is checked when it is read
        return errors, notes
    block, pocket = cfg.workpiece.block, cfg.tool_path.pocket
    height = block.upper_mm[2] - block.lower_mm[2]
    depth = pocket.upper_mm[2] - pocket.lower_mm[2]
    a = cfg.cutting.axial_depth_mm
    if a > height:
        errors.append(ConfigIssue("cutting.axial_depth_mm", a, f"the axial depth of cut exceeds the block height "
                                  f"{height:g} mm: the cut cannot be made as described"))
    elif a > depth:
        errors.append(ConfigIssue("cutting.axial_depth_mm", a, f"the axial depth of cut exceeds the pocket depth "
                                  f"{depth:g} mm: the tool would cut below the pocket floor"))
    d = cfg.tool.diameter_mm
    for axis, name in ((0, "x"), (1, "y")):
        width = pocket.upper_mm[axis] - pocket.lower_mm[axis]
        if d > width + 1e-9:
            errors.append(ConfigIssue("tool.diameter_mm", d, f"the tool is wider than the pocket along {name} "
                                      f"({width:g} mm): the pocket cannot be cut with it"))
            break
    c = cfg.cutting
    f_z = c.feed_rate_mm_per_s * 60 / (c.spindle_speed_rpm * cfg.tool.flutes)  # mm per tooth
    slip = "; did you give mm/min?" if f_z / 60 <= 1 else ""
    if f_z > d / 2:
        errors.append(ConfigIssue("cutting.feed_rate_mm_per_s", c.feed_rate_mm_per_s,
                                  f"the feed per tooth would be {f_z:.3g} mm, more than the tool radius "
                                  f"{d / 2:g} mm{slip}"))
    elif f_z > 2:
        notes.append(ConfigIssue("cutting.feed_rate_mm_per_s", c.feed_rate_mm_per_s,
                                 f"unusual: a feed per tooth of {f_z:.3g} mm (typically 0.01–1 mm){slip}"))
    return errors, notes


def _limit(path, value, what: str, amount, limit_name: str, advice: str) -> ConfigIssue:
    return ConfigIssue(path, value, f"{what} {amount:,}, over the limit {LIMITS[limit_name]:,} "
                       f"({limit_name}); {advice}")


def _fe_dof(cfg: ConfigSpec) -> int:
    """A lower bound on the FE mesh's degrees of freedom (a uniform grid at the element size)."""
    size = np.subtract(cfg.workpiece.block.upper_mm, cfg.workpiece.block.lower_mm)
    nodes = np.prod([math.ceil(s / cfg.analysis.flexible.element_size_mm) + 1 for s in size], dtype=float)
    return int(3 * nodes) if nodes < 1e15 else 10**15


def work_issues(cfg: ConfigSpec) -> list[ConfigIssue]:
    """Input size and derived work over :data:`LIMITS`, each naming the setting that drove it."""
    issues = []
    fx, an, tp = cfg.fixture, cfg.analysis, cfg.tool_path
    if len(fx.contacts) > MAX_CONTACTS:
        issues.append(_limit("fixture.contacts", f"{len(fx.contacts)} contacts", "contacts", len(fx.contacts),
                             "MAX_CONTACTS", "a fixture has a handful"))
    if len(fx.elements) > MAX_ELEMENTS:
        issues.append(_limit("fixture.elements", f"{len(fx.elements)} elements", "elements", len(fx.elements),
                             "MAX_ELEMENTS", "define each element geometry once"))
    if tp is not None:
        axis = "xy".index(tp.pass_direction[1])
        length = tp.pocket.upper_mm[axis] - tp.pocket.lower_mm[axis]
    else:  # a program's pass lengths are checked once it is read (clampopt.io.config.program_work_issues)
        length = an.sample_spacing_mm
    n_pos = max(2, math.ceil(length / an.sample_spacing_mm) + 1)
    if n_pos > MAX_SAMPLES_PER_PASS:
        issues.append(_limit("analysis.sample_spacing_mm", an.sample_spacing_mm,
                             f"a pass of {length:g} mm sampled at", n_pos, "MAX_SAMPLES_PER_PASS",
                             f"use a spacing of at least {length / (MAX_SAMPLES_PER_PASS - 1):.3g} mm"))
        return issues
    n_t = an.steps_per_tooth * cfg.tool.flutes
    if n_t > MAX_STEPS_PER_REVOLUTION:
        issues.append(_limit("analysis.steps_per_tooth", an.steps_per_tooth,
                             f"{cfg.tool.flutes} flutes give time samples per revolution", n_t,
                             "MAX_STEPS_PER_REVOLUTION", "use fewer steps per tooth"))
        return issues
    n_c = len(fx.contacts)
    largest = n_pos * n_t * max(6, 3 * n_c) * 16  # complex (positions, samples, contact dof)
    if largest > MAX_ARRAY_BYTES:
        issues.append(_limit("analysis.sample_spacing_mm", an.sample_spacing_mm,
                             f"with analysis.steps_per_tooth {an.steps_per_tooth} the largest array (bytes) is",
                             largest, "MAX_ARRAY_BYTES", "sample the pass more coarsely or use fewer steps"))
    steps = an.revolutions * n_t * n_pos
    if steps > MAX_NONLINEAR_STEPS:
        issues.append(_limit("analysis.revolutions", an.revolutions,
                             f"{n_pos} positions x {n_t} samples per revolution give nonlinear time steps", steps,
                             "MAX_NONLINEAR_STEPS", "fewer revolutions, steps per tooth or positions"))
    if cfg.gcode is not None:
        size = np.subtract(cfg.workpiece.block.upper_mm, cfg.workpiece.block.lower_mm)
        cells = float(np.prod([math.ceil(v / cfg.gcode.resolution_mm) for v in size[:2]]))
        if cells > MAX_ZMAP_CELLS:
            issues.append(_limit("gcode.resolution_mm", cfg.gcode.resolution_mm, "the Z-map of the block would have "
                                 "cells", int(min(cells, 1e18)), "MAX_ZMAP_CELLS", "use coarser cells"))
    dof = _fe_dof(cfg)
    if dof > MAX_FE_DOF:
        issues.append(_limit("analysis.flexible.element_size_mm", an.flexible.element_size_mm,
                             "the finite-element mesh would have degrees of freedom", dof, "MAX_FE_DOF",
                             "use larger elements"))
    evals = cfg.optimizer.particles * cfg.optimizer.max_iterations
    if evals > MAX_OPTIMIZER_EVALUATIONS:
        issues.append(_limit("optimizer.particles", cfg.optimizer.particles,
                             f"with optimizer.max_iterations {cfg.optimizer.max_iterations} the evaluations are",
                             evals, "MAX_OPTIMIZER_EVALUATIONS", "use fewer particles or iterations"))
    return issues


def time_domain_limit(cfg: ConfigSpec) -> str | None:
    """Why ``simulate --time-domain`` would exceed :data:`MAX_TIME_STEPS` (``None``: it does not):
    the pass length over the feed rate, at ``steps_per_tooth`` steps a tooth period."""
    tp, c = cfg.tool_path, cfg.cutting
    if tp is None:
        return None  # refused for programs by the time-domain model itself
    axis = "xy".index(tp.pass_direction[1])
    length = tp.pocket.upper_mm[axis] - tp.pocket.lower_mm[axis]
    teeth_per_s = c.spindle_speed_rpm / 60 * cfg.tool.flutes
    steps = math.ceil(length / c.feed_rate_mm_per_s * teeth_per_s * cfg.analysis.steps_per_tooth)
    if steps <= MAX_TIME_STEPS:
        return None
    return (f"--time-domain: a pass of {length:g} mm at cutting.feed_rate_mm_per_s {c.feed_rate_mm_per_s:g} with "
            f"analysis.steps_per_tooth {cfg.analysis.steps_per_tooth} takes {steps:,} time steps, over the limit "
            f"{MAX_TIME_STEPS:,} (MAX_TIME_STEPS)")


def plausibility(cfg: ConfigSpec) -> list[ConfigIssue]:
    """Errors of this module; its warnings are issued as :class:`ConfigWarning`."""
    r_err, r_warn = range_issues(cfg)
    if r_err:
        return r_err
    g_err, g_warn = geometry_issues(cfg)
    errors = g_err + work_issues(cfg)
    if not errors:
        for note in r_warn + g_warn:
            warnings.warn(ConfigWarning(str(note)), stacklevel=3)
    return errors
