"""Conversion of a validated configuration into the SI objects of a :class:`Case`, once.

Every unit conversion of the package happens here (mm -> m, GPa -> Pa, N/mm^2 -> Pa, ...):
library code reads the SI objects only. Named choices are resolved to their registered
names (``analysis.criterion: default`` -> ``liftoff-restraint``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from clampopt.model import contact as ct
from clampopt.model.case import STANDARD_GRAVITY_M_PER_S2, Analysis, Case, Cutting, FlexibleAnalysis, Material
from clampopt.model.dynamics import RayleighDamping, SpindleAxis
from clampopt.model.fixture import Fixture, contact_frames
from clampopt.model.geometry import Box, ToolPath, Workpiece
from clampopt.model.contact_laws import MaterialPair
from clampopt.model.uncertainty import UncertaintySet
from clampopt.registry import CHATTER_METHODS, CONTACT_LAWS, CRITERIA, WORKPIECE_MODELS
from clampopt.io.schema import UNIT_SUFFIXES, AnalysisSpec, BoxSpec, ConfigSpec, ContactSpec, DampingSpec, ElementSpec

MM = 1e-3  # m
SURFACE_TOLERANCE_M = 0.01 * MM  # a contact point this close to a face lies on it


def box_m(spec: BoxSpec) -> Box:
    return Box(np.array(spec.lower_mm) * MM, np.array(spec.upper_mm) * MM)


def position_m(spec: ContactSpec) -> np.ndarray:
    return np.asarray(spec.position_mm, float) * MM


def contact_normal(spec: ContactSpec, block: Box) -> tuple[np.ndarray | None, str | None]:
    """Inward unit normal of a contact: given, or derived from the face it lies on; or
    ``None`` and the reason it cannot be had."""
    if spec.normal is not None:
        n = np.asarray(spec.normal, float)
        norm = np.linalg.norm(n)
        if norm == 0:
            return None, "normal must be a non-zero vector"
        return n / norm, None
    p = position_m(spec)
    faces = []
    for axis in range(3):
        for side, plane in ((-1.0, block.lower_m[axis]), (1.0, block.upper_m[axis])):
            if abs(p[axis] - plane) <= SURFACE_TOLERANCE_M:
                faces.append((axis, side))
    if len(faces) != 1:
        return None, "normal cannot be derived (the point is on an edge or on no face): give it explicitly"
    axis, side = faces[0]
    n = np.zeros(3)
    n[axis] = -side
    return n, None


def _workpiece_stiffness(k) -> list[float]:
    if k is None:
        return [math.inf] * 3
    return [float(k)] * 3 if isinstance(k, (int, float)) else list(k)


def element_si(el: ElementSpec) -> dict[str, float]:
    """The law fields of an element in SI: ``_mm`` -> ``_m``, ``_gpa`` -> ``_pa`` (the
    keyword arguments of its law's ``from_element``)."""
    out = {}
    for name, value in el.law_fields().items():
        for suffix, (si, factor) in UNIT_SUFFIXES.items():
            if name.endswith(suffix):
                name, value = name[: -len(suffix)] + si, value * factor
                break
        out[name] = float(value)
    return out


def build_fixture(cfg: ConfigSpec) -> Fixture:
    """Contacts ordered locators first, then clamps, each with the contact law of its
    element (docs/model.md Section 2)."""
    fx = cfg.fixture
    block = box_m(cfg.workpiece.block)
    ordered = [c for c in fx.contacts if c.kind == "locator"] + [c for c in fx.contacts if c.kind == "clamp"]
    mat = cfg.workpiece.material
    laws = []
    for c in ordered:
        el = fx.elements[c.element]
        m = el.material or fx.material
        pair = MaterialPair(mat.youngs_modulus_gpa * 1e9, mat.poisson_ratio, mat.yield_strength_mpa * 1e6,
                            m.youngs_modulus_gpa * 1e9, m.poisson_ratio)
        r_w = math.inf if c.surface_radius_mm is None else c.surface_radius_mm * MM
        laws.append(CONTACT_LAWS.get(el.law).from_element(pair, surface_radius_m=r_w, **element_si(el)))
    laws = ct.contact_laws(
        laws,
        np.array([_workpiece_stiffness(c.workpiece_stiffness_n_per_m) for c in ordered], float),
        np.array([fx.friction_coefficient if c.friction_coefficient is None else c.friction_coefficient
                  for c in ordered], float),
    )
    normals = np.array([contact_normal(c, block)[0] for c in ordered])
    return Fixture(
        names=tuple(c.name for c in ordered),
        n_locators=sum(c.kind == "locator" for c in ordered),
        positions_m=np.array([position_m(c) for c in ordered]),
        normals=normals,
        frames=contact_frames(normals),
        laws=laws,
        nominal_clamp_forces_n=np.array(fx.clamp_forces_n, float),
        enforce_yield=fx.contact_yield == "enforce",
        min_locator_force_n=fx.min_locator_force_n,
        **_actuators([c for c in ordered if c.kind == "clamp"]),
    )


def _actuators(clamps) -> dict:
    """Per-clamp actuator limits (N) and piston areas (m^2), nan where not given."""
    def col(key, factor=1.0):
        return np.array([np.nan if getattr(c, key) is None else getattr(c, key) * factor for c in clamps], float)
    return dict(clamp_min_force_n=col("min_force_n"), clamp_max_force_n=col("max_force_n"),
                clamp_piston_area_m2=col("piston_area_mm2", MM * MM))


def build_cutting(cfg: ConfigSpec) -> Cutting:
    t, c, k = cfg.tool, cfg.cutting, cfg.cutting_coefficients
    def si(v):  # None (a G-code program gives it per position): nan, never used for a program
        return math.nan if v is None else v * MM

    return Cutting(
        spindle_speed_rpm=c.spindle_speed_rpm,
        feed_rate_m_per_s=si(c.feed_rate_mm_per_s),
        axial_depth_m=si(c.axial_depth_mm),
        radial_depth_m=si(c.radial_depth_mm),
        down_milling=(c.milling or "down") == "down",
        diameter_m=t.diameter_mm * MM,
        flutes=t.flutes,
        helix_angle_rad=math.radians(t.helix_angle_deg),
        helix_model=t.helix_model,
        helix_slices=t.helix_slices,
        runout_m=np.array(t.runout_mm if t.runout_mm is not None else [0.0] * t.flutes) * MM,
        k_tc_pa=k.tangential_cutting_n_per_mm2 * 1e6,
        k_rc_pa=k.radial_cutting_n_per_mm2 * 1e6,
        k_ac_pa=k.axial_cutting_n_per_mm2 * 1e6,
        k_te_n_per_m=k.tangential_edge_n_per_mm * 1e3,
        k_re_n_per_m=k.radial_edge_n_per_mm * 1e3,
        k_ae_n_per_m=k.axial_edge_n_per_mm * 1e3,
    )


def build_damping(d: DampingSpec) -> RayleighDamping:
    if d.ratios is not None:
        r1, r2 = d.ratios
        return RayleighDamping.from_ratios(r1.frequency_hz, r1.damping_ratio, r2.frequency_hz, r2.damping_ratio)
    return RayleighDamping(d.rayleigh_alpha_per_s or 0.0, d.rayleigh_beta_s or 0.0)


def build_analysis(a: AnalysisSpec) -> Analysis:
    f = a.flexible
    return Analysis(
        criterion=CRITERIA.canonical(a.criterion),
        sample_spacing_m=a.sample_spacing_mm * MM,
        steps_per_tooth=a.steps_per_tooth,
        harmonics=a.harmonics,
        modes=a.modes,
        revolutions=a.revolutions,
        friction_facets=a.friction_facets,
        chatter_method=CHATTER_METHODS.canonical(a.chatter_method),
        chatter_intervals=a.chatter_intervals,
        chatter_decides=a.chatter == "decide",
        lobes_min_rpm=a.lobes_min_rpm,
        lobes_max_rpm=a.lobes_max_rpm,
        lobes_speeds=a.lobes_speeds,
        flexible=FlexibleAnalysis(f.element_size_mm * MM, f.patch_half_size_mm * MM, f.modes,
                                  f.wall_elements),
    )


def build_workpiece(cfg: ConfigSpec, source: str = "<config>") -> Workpiece:
    """The block with its tool path: the stripe generator, or the G-code program (read relative
    to the configuration's folder; :class:`clampopt.toolpath.gcode.GcodeError` or ``OSError``
    when it cannot be used)."""
    if cfg.gcode is not None:
        return build_gcode_workpiece(cfg, source)
    tp = cfg.tool_path
    tool_path = ToolPath(
        pocket=box_m(tp.pocket),
        depth_per_level_m=tp.depth_per_level_mm * MM,
        radial_step_m=tp.radial_step_mm * MM,
        pass_direction=tp.pass_direction,
        stripe_direction=tp.stripe_direction,
        tool_radius_m=cfg.tool.diameter_mm * MM / 2,
        axial_depth_m=cfg.cutting.axial_depth_mm * MM,
    )
    return Workpiece(box_m(cfg.workpiece.block), cfg.workpiece.material.density_kg_per_m3, tool_path)


def config_relative(path: str, source: str) -> Path:
    """``path`` relative to the configuration's folder (the current folder for a
    configuration given as text)."""
    p = Path(path).expanduser()
    base = Path(source).parent if source and not source.startswith("<") else Path.cwd()
    return p if p.is_absolute() else base / p


def build_spindle(cfg: ConfigSpec, source: str) -> tuple[tuple[SpindleAxis, ...], tuple[tuple[str, str], ...]]:
    """The spindle-tool modes, typed or fitted to a measured FRF (``frf_file``,
    :func:`clampopt.frf.fit.measured_axis_modes`: :class:`~clampopt.frf.data.FrfInputError`
    when the file gives no fit), and the measured files' SHA-256 by axis (an input of the
    results' digest)."""
    from clampopt.io.schema import MeasuredAxisSpec

    axes, digests = [], {}
    for axis in ("x", "y", "z"):
        spec = getattr(cfg.spindle, axis)
        if isinstance(spec, MeasuredAxisSpec):
            from clampopt.frf.data import FrfInputError
            from clampopt.frf.fit import measured_axis_modes

            try:
                modes, digests[axis] = measured_axis_modes(config_relative(spec.frf_file, source), spec)
            except FrfInputError as exc:
                exc.field = f"spindle.{axis}.frf_file"  # the configuration's field, for its error
                raise
            axes += [SpindleAxis(axis, *m) for m in modes]
        else:
            axes += [SpindleAxis(axis, a.natural_frequency_hz, a.stiffness_n_per_m, a.damping_ratio)
                     for a in cfg.spindle.modes(axis)]
    return tuple(axes), tuple(digests.items())


def gcode_program_path(cfg: ConfigSpec, source: str) -> Path:
    """The program file of ``cfg.gcode``, relative to the configuration's folder (the current
    folder for a configuration given as text)."""
    return config_relative(cfg.gcode.program, source)


def build_gcode_workpiece(cfg: ConfigSpec, source: str) -> Workpiece:
    from clampopt.toolpath.passes import GcodeWorkpiece, build_gcode_tool_path

    g = cfg.gcode
    block = box_m(cfg.workpiece.block)
    tool_path = build_gcode_tool_path(
        gcode_program_path(cfg, source), g.program_zero_mm, block, cfg.tool.diameter_mm * MM / 2, cfg.tool.flutes,
        cfg.cutting.spindle_speed_rpm, g.resolution_mm * MM, g.passes,
        np.array(g.safe_box_mm.lower_mm) * MM, np.array(g.safe_box_mm.upper_mm) * MM)
    return GcodeWorkpiece(block, cfg.workpiece.material.density_kg_per_m3, tool_path)


def build_case(cfg: ConfigSpec, text: str, source: str = "<config>") -> Case:
    """The SI objects of a spec that has passed :func:`clampopt.io.validate.physical_issues`."""
    mat = cfg.workpiece.material
    spindle, measured = build_spindle(cfg, source)
    return Case(
        source=source,
        text=text,
        spec=cfg,
        workpiece=build_workpiece(cfg, source),
        material=Material(mat.density_kg_per_m3, mat.youngs_modulus_gpa * 1e9, mat.poisson_ratio,
                          mat.yield_strength_mpa * 1e6, mat.damping_ratio),
        workpiece_model=WORKPIECE_MODELS.canonical(cfg.workpiece.model),
        fixture=build_fixture(cfg),
        cutting=build_cutting(cfg),
        gravity_m_per_s2=STANDARD_GRAVITY_M_PER_S2 if cfg.gravity else 0.0,
        damping=build_damping(cfg.fixture_damping),
        spindle=spindle,
        measured_sha256=measured,
        analysis=build_analysis(cfg.analysis),
        optimizer=cfg.optimizer,
        uncertainty=build_uncertainty(cfg),
    )


def build_uncertainty(cfg: ConfigSpec):
    """The ``uncertainty`` section as an :class:`~clampopt.model.uncertainty.UncertaintySet`
    (None when omitted or when every input is exact)."""
    if cfg.uncertainty is None or cfg.uncertainty.is_exact():
        return None
    return UncertaintySet.from_spec(cfg.uncertainty, sum(c.kind == "clamp" for c in cfg.fixture.contacts))
