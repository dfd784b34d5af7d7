"""Schema of the YAML configuration: pydantic models only (machinists' units, the unit in
every field name, a description on every field).

Types and ranges are checked here; physical checks (contact on the surface, inward normal,
pocket inside the block, deterministic location) are in :mod:`clampopt.io.validate`; the
conversion to SI is in :mod:`clampopt.io.build`. Named choices (``analysis.criterion``,
``optimizer.method``, ``workpiece.model``, ``analysis.chatter_method``) are validated against the registries of
:mod:`clampopt.registry`, whose names are the only list of what is allowed. The spec keeps a
name as written (an alias such as ``default`` stays ``default``); the SI objects carry the
registered name.

``OptimizerSpec`` is also the optimiser's settings type (``clampopt.study.optimize.Settings``):
its fields are already in SI (forces in N).
"""

from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator,
                      model_validator)

from clampopt.registry import CHATTER_METHODS, CONTACT_LAWS, CRITERIA, OPTIMIZERS, WORKPIECE_MODELS, Registry

Vec3 = tuple[float, float, float]
Direction = Literal["+x", "-x", "+y", "-y"]


def _registered(registry: Registry) -> AfterValidator:
    """A validator accepting the names (and aliases) of ``registry``; the error lists them."""

    def check(value: str) -> str:
        registry.canonical(value)  # UnknownChoiceError (a ValueError) names what is allowed
        return value

    return AfterValidator(check)


CriterionName = Annotated[str, _registered(CRITERIA)]
OptimizerName = Annotated[str, _registered(OPTIMIZERS)]
WorkpieceModelName = Annotated[str, _registered(WORKPIECE_MODELS)]
ContactLawName = Annotated[str, _registered(CONTACT_LAWS)]
ChatterMethodName = Annotated[str, _registered(CHATTER_METHODS)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class BoxSpec(Strict):
    lower_mm: Vec3 = Field(description="lowest corner (x, y, z), workpiece frame")
    upper_mm: Vec3 = Field(description="highest corner (x, y, z), workpiece frame")

    @model_validator(mode="after")
    def _ordered(self):
        if any(lo >= hi for lo, hi in zip(self.lower_mm, self.upper_mm)):
            raise ValueError(f"lower_mm {list(self.lower_mm)} must be below upper_mm {list(self.upper_mm)} "
                             "on every axis")
        return self


class WorkpieceMaterial(Strict):
    name: str = Field(default="", description="label only")
    density_kg_per_m3: float = Field(gt=0, description="mass density")
    youngs_modulus_gpa: float = Field(gt=0, description="Young's modulus")
    poisson_ratio: float = Field(gt=-1.0, lt=0.5, description="Poisson's ratio")
    yield_strength_mpa: float = Field(gt=0, description="yield strength (contact yield limit, eq. (21))")
    damping_ratio: float = Field(default=0.003, ge=0, lt=1, description="damping ratio of the workpiece's own "
                                 "elastic deformation (flexible model; blended per mode with the fixture's by "
                                 "strain energy, docs/model.md 4.5): a monolithic aluminium part 0.001-0.005")


class WorkpieceSpec(Strict):
    model: WorkpieceModelName = Field(default="rigid",
                                      description="workpiece model, a name in clampopt.registry.WORKPIECE_MODELS")
    block: BoxSpec = Field(description="the uncut block")
    material: WorkpieceMaterial = Field(description="workpiece material")


class ElementMaterial(Strict):
    name: str = Field(default="", description="label only")
    youngs_modulus_gpa: float = Field(gt=0, description="Young's modulus of the fixture element")
    poisson_ratio: float = Field(gt=-1.0, lt=0.5, description="Poisson's ratio of the fixture element")


class ElementSpec(Strict):
    """A fixture element: its contact law (a name in ``clampopt.registry.CONTACT_LAWS``) and
    the fields that law needs (``required`` / ``optional`` of its class in
    :mod:`clampopt.model.contact_laws`, there in SI: ``_mm`` -> ``_m``)."""

    law: ContactLawName = Field(default="spherical-tip", description="contact law of the element, a name in "
                                "clampopt.registry.CONTACT_LAWS")
    body_radius_mm: Optional[float] = Field(default=None, gt=0, description="radius of the cylindrical element body")
    length_mm: Optional[float] = Field(default=None, gt=0,
                                       description="length of the element body (its axial compliance)")
    tip_radius_mm: Optional[float] = Field(default=None, gt=0, description="spherical-tip: tip radius (Hertz contact)")
    pad_radius_mm: Optional[float] = Field(default=None, gt=0, description="flat-pad: radius a of the pad's face")
    normal_stiffness_n_per_m: Optional[float] = Field(default=None, gt=0,
                                                      description="measured-spring: normal stiffness")
    tangential_stiffness_n_per_m: Optional[float] = Field(default=None, gt=0,
                                                          description="measured-spring: tangential stiffness")
    rated_load_n: Optional[float] = Field(default=None, gt=0,
                                          description="measured-spring: rated load (its yield limit); omitted: none")
    material: Optional[ElementMaterial] = Field(default=None, description="default: fixture.material")

    def law_fields(self) -> dict[str, float]:
        """The law-specific fields given (units as written), ``law`` and ``material`` excluded."""
        return {k: v for k, v in self.model_dump(exclude={"law", "material"}).items() if v is not None}

    @model_validator(mode="after")
    def _law_fields(self):
        law = CONTACT_LAWS.get(self.law)
        si = {_si_name(k) for k in self.law_fields()}
        missing = [f for f in law.required if f not in si]
        extra = sorted(f for f in si if f not in law.required + law.optional)
        if missing:
            raise ValueError(f"law {self.law!r} needs {', '.join(_spec_name(f) for f in missing)}")
        if extra:
            raise ValueError(f"law {self.law!r} takes {', '.join(_spec_name(f) for f in law.required + law.optional)}"
                             f", not {', '.join(_spec_name(f) for f in extra)}")
        return self


#: unit suffixes of element fields and their SI counterparts (with the factor to SI)
UNIT_SUFFIXES = {"_mm": ("_m", 1e-3), "_gpa": ("_pa", 1e9)}


def _si_name(name: str) -> str:
    for suffix, (si, _) in UNIT_SUFFIXES.items():
        if name.endswith(suffix):
            return name[: -len(suffix)] + si
    return name


def _spec_name(si_name: str) -> str:
    for suffix, (si, _) in UNIT_SUFFIXES.items():
        if si_name.endswith(si) and not si_name.endswith("_n_per_m"):
            return si_name[: -len(si)] + suffix
    return si_name


class ContactSpec(Strict):
    name: str = Field(min_length=1, description="unique contact name (L1, C1, ...)")
    kind: Literal["locator", "clamp"] = Field(description="locator (fixed) or clamp (force-controlled)")
    position_mm: Vec3 = Field(description="contact point on the workpiece surface, workpiece frame")
    normal: Optional[Vec3] = Field(default=None, description="inward normal; derived from the face when omitted")
    element: str = Field(description="key into fixture.elements")
    surface_radius_mm: Optional[float] = Field(default=None, gt=0,
                                               description="workpiece surface curvature radius; omitted: flat face")
    workpiece_stiffness_n_per_m: Union[None, float, Vec3] = Field(
        default=None, description="local workpiece stiffness k_w (x_i, y_i, z_i) in series; omitted: rigid")
    friction_coefficient: Optional[float] = Field(default=None, ge=0,
                                                  description="default: fixture.friction_coefficient")
    min_force_n: Optional[float] = Field(default=None, gt=0,
                                         description="clamp only: actuator's smallest force (overrides lower_bound_n)")
    max_force_n: Optional[float] = Field(default=None, gt=0,
                                         description="clamp only: actuator's largest force (caps the optimiser)")
    piston_area_mm2: Optional[float] = Field(default=None, gt=0,
                                             description="clamp only: hydraulic piston area; results give bar")

    @model_validator(mode="after")
    def _actuator(self):
        given = [k for k in ("min_force_n", "max_force_n", "piston_area_mm2") if getattr(self, k) is not None]
        if given and self.kind != "clamp":
            raise ValueError(f"{', '.join(given)}: only a clamp has an actuator ({self.name} is a {self.kind})")
        if self.min_force_n is not None and self.max_force_n is not None and self.min_force_n >= self.max_force_n:
            raise ValueError(f"{self.name}: min_force_n {self.min_force_n:g} N must be below max_force_n "
                             f"{self.max_force_n:g} N")
        return self


class FixtureSpec(Strict):
    material: ElementMaterial = Field(description="default material of the fixture elements")
    elements: dict[str, ElementSpec] = Field(description="element geometries by name")
    contacts: list[ContactSpec] = Field(min_length=1, description="locators and clamps")
    friction_coefficient: float = Field(ge=0, description="static friction coefficient at every contact")
    clamp_forces_n: list[float] = Field(description="nominal clamp forces, one per clamp in contact order")
    contact_yield: Literal["enforce", "report"] = Field(
        default="report", description="eq. (21) contact yield limit: enforce in the statics, or only report it")
    min_locator_force_n: float = Field(default=0.0, ge=0, description="P_min of the restraint check")

    @model_validator(mode="after")
    def _elements(self):
        for c in self.contacts:
            el = self.elements.get(c.element)
            if el is None:
                continue  # named in clampopt.io.validate
            if c.surface_radius_mm is not None and not CONTACT_LAWS.get(el.law).curved_surface:
                raise ValueError(f"contact {c.name}: surface_radius_mm {c.surface_radius_mm:g} is given but element "
                                 f"{c.element!r} has law {el.law!r}, which is for flat faces only")
        return self


class ToolSpec(Strict):
    diameter_mm: float = Field(gt=0, description="cutter diameter")
    flutes: int = Field(ge=1, le=64, description="number of teeth")
    helix_angle_deg: float = Field(default=0.0, ge=0, lt=80, description="helix angle")
    helix_model: bool = Field(default=False, description="model the helix (axial slices, F_z); off as in the paper")
    helix_slices: int = Field(default=16, ge=1, le=256, description="axial slices of the helix model")
    runout_mm: Optional[list[float]] = Field(default=None, description="radial runout per tooth; omitted: none")


#: machinists' words for the milling mode, read as the model's names
MILLING_ALIASES = {"climb": "down", "conventional": "up"}
Milling = Annotated[Literal["down", "up"],
                    BeforeValidator(lambda v: MILLING_ALIASES.get(v.strip().lower(), v) if isinstance(v, str) else v)]


class CuttingSpec(Strict):
    spindle_speed_rpm: float = Field(gt=0, description="spindle speed (a G-code program's S words must agree)")
    feed_rate_mm_per_s: Optional[float] = Field(default=None, gt=0, description="feed rate (stripe generator; a "
                                                "G-code program gives its own F)")
    axial_depth_mm: Optional[float] = Field(default=None, gt=0, description="axial depth of cut (stripe generator; "
                                            "from the in-process workpiece for a G-code program)")
    radial_depth_mm: Optional[float] = Field(default=None, gt=0, description="radial depth of cut, at most the "
                                             "diameter (stripe generator; from the in-process workpiece for a "
                                             "G-code program)")
    milling: Optional[Milling] = Field(default=None, description="down or up milling (stripe generator, default "
                                       "down); the machinist's climb (= down) and conventional (= up) are accepted. "
                                       "A G-code program's follows from M3/M4 and where the material is")


class CoefficientsSpec(Strict):
    source: str = Field(default="", description="where the coefficients come from (label only)")
    tangential_cutting_n_per_mm2: float = Field(ge=0, description="K_tc")
    radial_cutting_n_per_mm2: float = Field(ge=0, description="K_rc")
    axial_cutting_n_per_mm2: float = Field(default=0.0, ge=0, description="K_ac")
    tangential_edge_n_per_mm: float = Field(default=0.0, ge=0, description="K_te")
    radial_edge_n_per_mm: float = Field(default=0.0, ge=0, description="K_re")
    axial_edge_n_per_mm: float = Field(default=0.0, ge=0, description="K_ae")


class ToolPathSpec(Strict):
    pocket: BoxSpec = Field(description="the pocket removed, milled from the block's top face")
    depth_per_level_mm: float = Field(gt=0, description="depth of each level")
    radial_step_mm: float = Field(gt=0, description="stripe width within a level")
    pass_direction: Direction = Field(default="+x", description="feed direction of every pass")
    stripe_direction: Direction = Field(default="-y", description="direction successive stripes advance "
                                        "(perpendicular to pass_direction)")


class GcodeSpec(Strict):
    program: str = Field(description="the NC program file, relative to the configuration's folder "
                         "(docs/model.md Section 9.5 lists the G-code read)")
    program_zero_mm: Vec3 = Field(description="the program's origin (its work offset, e.g. G54) in workpiece "
                                  "coordinates")
    safe_box_mm: BoxSpec = Field(description="machine-safe box in workpiece coordinates: every move of the tool "
                                 "tip must stay inside it")
    passes: Literal["moves", "levels"] = Field(default="moves", description="moves: a pass is each feed move that "
                                               "removes material (collinear ones merged); levels: every cutting "
                                               "move at one Z level is one pass")
    resolution_mm: float = Field(default=0.5, gt=0, description="Z-map cell size of the in-process workpiece "
                                 "(mass properties and removed volume; the engagement is exact)")


class AxisDynamicsSpec(Strict):
    natural_frequency_hz: float = Field(gt=0, description="natural frequency of the spindle-tool axis")
    stiffness_n_per_m: float = Field(gt=0, description="modal stiffness")
    damping_ratio: float = Field(ge=0, lt=1, description="modal damping ratio")


class MeasuredAxisSpec(Strict):
    """A measured tool-tip FRF, fitted as `clampopt fit-frf` fits it when the configuration is
    loaded; its modes are the axis's (docs/measured.md)."""

    frf_file: str = Field(description="the FRF file (UFF 58 .uff/.unv, CutPro-style .frf/.txt, .csv), relative "
                          "to the configuration's folder")
    band_hz: Optional[tuple[float, float]] = Field(default=None, description="the band fitted, Hz "
                                                                   "(default: the file's)")
    units: Optional[str] = Field(default=None, description="the FRF's unit where the file does not say it, e.g. "
                                 "m/N, m/s^2/N, g/N")
    modes: Optional[int] = Field(default=None, ge=1, le=12, description="modes fitted (default: the stabilisation "
                                 "chart's)")
    dataset: int = Field(default=1, ge=1, description="which FRF of a file with several")


AxisSpec = Union[AxisDynamicsSpec, list[AxisDynamicsSpec], MeasuredAxisSpec]


class SpindleSpec(Strict):
    x: AxisSpec = Field(description="spindle-tool mode along x, a list of modes (e.g. from `clampopt fit-frf`), "
                        "or a measured FRF to fit (`frf_file`)")
    y: AxisSpec = Field(description="spindle-tool mode(s) along y, or a measured FRF")
    z: Optional[AxisSpec] = Field(default=None, description="along z; omitted: rigid")

    @field_validator("x", "y", "z")
    @classmethod
    def _some_mode(cls, v):
        if isinstance(v, list) and not v:
            raise ValueError("at least one mode (omit z for a rigid axis)")
        return v

    def modes(self, axis: str) -> list[AxisDynamicsSpec]:
        """The typed modes of ``axis`` (none for an omitted z or a measured FRF)."""
        v = getattr(self, axis)
        if v is None or isinstance(v, MeasuredAxisSpec):
            return []
        return list(v) if isinstance(v, list) else [v]


class DampingRatioAt(Strict):
    frequency_hz: float = Field(gt=0, description="frequency at which the ratio is given")
    damping_ratio: float = Field(ge=0, lt=1, description="damping ratio at that frequency")


class DampingSpec(Strict):
    rayleigh_alpha_per_s: Optional[float] = Field(default=None, ge=0, description="mass-proportional coefficient")
    rayleigh_beta_s: Optional[float] = Field(default=None, ge=0, description="stiffness-proportional coefficient")
    ratios: Optional[list[DampingRatioAt]] = Field(default=None, min_length=2, max_length=2,
                                                   description="two damping ratios instead of alpha and beta")

    @model_validator(mode="after")
    def _one_form(self):
        rayleigh = self.rayleigh_alpha_per_s is not None or self.rayleigh_beta_s is not None
        if rayleigh == (self.ratios is not None):
            raise ValueError("give either rayleigh_alpha_per_s and rayleigh_beta_s, or two ratios")
        if self.ratios is not None and self.ratios[0].frequency_hz == self.ratios[1].frequency_hz:
            raise ValueError("the two damping ratios must be at different frequencies")
        return self


class OptimizerSpec(Strict):
    """Optimiser settings (paper Table 5); also ``clampopt.study.optimize.Settings``."""

    method: OptimizerName = Field(default="pso", description="a name in clampopt.registry.OPTIMIZERS")
    particles: int = Field(default=30, ge=2, le=10_000, description="PSO swarm size")
    max_iterations: int = Field(default=50, ge=1, le=100_000, description="PSO iterations at most")
    inertia_weight_start: float = Field(default=0.9, ge=0, description="PSO inertia weight w at the first iteration")
    inertia_weight_end: float = Field(default=0.4, ge=0, description="w at the last iteration (linear in between)")
    c1: float = Field(default=1.0, ge=0, description="PSO cognitive coefficient (eq. 26)")
    c2: float = Field(default=1.0, ge=0, description="PSO social coefficient (eq. 26)")
    stall_iterations: int = Field(default=8, ge=1, le=100_000, description="stop after this many iterations without improvement")
    tolerance: float = Field(default=1e-3, ge=0, description="relative improvement that counts")
    lower_bound_n: float = Field(default=1000.0, gt=0, description="lower bound L_b of every clamp force")
    upper_bound_n: float = Field(default=8000.0, gt=0, description="initial upper bound U_b")
    bound_growth_factor: float = Field(default=1.5, gt=1, description="U_b grows by this while nothing is stable")
    upper_bound_ceiling_n: float = Field(default=64000.0, gt=0, description="U_b grows up to this")
    grid_tolerance_n: float = Field(default=1.0, gt=0, description="grid method: refine until the step is below")
    grid_points: int = Field(default=9, ge=3, le=101, description="grid method: points per axis")
    seed: int = Field(default=0, description="PSO random seed (with the pass index)")
    global_search_every: int = Field(
        default=16, ge=1, le=1_000_000,
        description="continuation (method rays): passes 1, 1+N, 1+2N, ... are solved by the full global search, "
                    "every other pass by a local search from the previous pass's answer, with the global search as "
                    "the fallback (1: every pass global; pso and grid always search each pass globally)")

    @model_validator(mode="after")
    def _bounds(self):
        if not self.lower_bound_n < self.upper_bound_n <= self.upper_bound_ceiling_n:
            raise ValueError("need lower_bound_n < upper_bound_n <= upper_bound_ceiling_n (given "
                             f"{self.lower_bound_n:g}, {self.upper_bound_n:g}, {self.upper_bound_ceiling_n:g} N)")
        return self

    @classmethod
    def from_spec(cls, spec: "OptimizerSpec", **overrides) -> "OptimizerSpec":
        """``spec`` with the non-None ``overrides`` applied, re-validated (ValueError naming
        the fields, e.g. on bounds out of order)."""
        data = spec.model_dump()
        data.update({k: v for k, v in overrides.items() if v is not None})
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            raise ValueError("; ".join(_describe(e) for e in err.errors())) from None


def _describe(error: dict) -> str:
    where = ".".join(str(p) for p in error["loc"])
    msg = error["msg"].removeprefix("Value error, ")
    return f"{where}: {msg}" if where else msg


class FlexibleSpec(Strict):
    element_size_mm: float = Field(default=25.0, gt=0, description="hexahedral element edge length")
    patch_half_size_mm: float = Field(default=10.0, gt=0, description="half side of each contact's coupling patch")
    modes: int = Field(default=12, ge=1, le=200, description="workpiece modes kept")
    wall_elements: int = Field(default=2, ge=2, le=8, description="elements at least through the thickness of "
                               "the pocket's walls and floor (a thinner wall than element_size_mm gets its own "
                               "grid planes)")


class AnalysisSpec(Strict):
    criterion: CriterionName = Field(default="nonlinear",
                                     description="stability criterion, a name (or alias) in "
                                                 "clampopt.registry.CRITERIA")
    sample_spacing_mm: float = Field(default=10.0, gt=0, description="tool positions along a pass at most this "
                                     "far apart, start and end included")
    steps_per_tooth: int = Field(default=64, ge=8, le=4096, description="time samples a tooth period")
    harmonics: int = Field(default=32, ge=1, le=4096, description="tooth-frequency harmonics of the steady-state response")
    modes: int = Field(default=6, ge=1, le=1000, description="rigid-body modes reported by the modal analysis")
    revolutions: int = Field(default=20, ge=1, le=1000, description="nonlinear simulation length in spindle revolutions")
    friction_facets: int = Field(default=8, ge=4, le=16, description="sides of the inscribed friction-cone "
                                 "polygon (restraint check)")
    chatter_method: ChatterMethodName = Field(default="fdm", description="discretisation of the regenerative "
                                              "delay equation (chatter and lobes), a name in "
                                              "clampopt.registry.CHATTER_METHODS: fdm (full discretisation, cubic "
                                              "Hermite present and quintic Lagrange delayed chip), fdm1 (Ding's "
                                              "first-order full discretisation), sd0 (zeroth-order "
                                              "semi-discretisation, the cross-check)")
    chatter_intervals: int = Field(default=40, ge=10, le=400, description="discretisation intervals a tooth period "
                                   "(chatter and lobes)")
    chatter: Literal["decide", "report"] = Field(
        default="decide", description="decide (default): regenerative chatter (monodromy spectral radius >= 1 at a "
        "sampled position, and growth in the regenerative arbiter) makes a candidate unstable under every "
        "criterion; report: chatter is computed and reported but decides nothing (the result file and the report "
        "say so on their first line; nothing is then certified against chatter)")
    lobes_min_rpm: float = Field(default=500.0, gt=0, description="stability lobes: lowest spindle speed")
    lobes_max_rpm: float = Field(default=8000.0, gt=0, description="stability lobes: highest spindle speed")
    lobes_speeds: int = Field(default=200, ge=2, le=5000, description="stability lobes: number of speeds")
    flexible: FlexibleSpec = Field(default=FlexibleSpec(), description="finite-element workpiece settings")


def _fraction(value: float) -> float:
    if not 0 <= value < 1:
        hint = " (a percentage? write 0.15 for 15 %)" if value >= 1 else ": a scatter is not negative"
        raise ValueError(f"{value:g} is not a relative scatter in [0, 1){hint}")
    return value


Scatter = Annotated[float, AfterValidator(_fraction)]


def _scatter(what: str):
    return Field(default=0.0, description=f"relative scatter (+-, a fraction) of {what}")


class UncertaintySpec(Strict):
    """Inputs as they are known on a shop floor (docs/robustness.md gives typical ranges and
    their sources). Every field is optional; an omitted one is exact. Relative scatters are
    fractions (0.15 = +-15 %)."""

    friction_coefficient: Optional[tuple[float, float]] = Field(
        default=None, description="[low, high] static friction coefficient at every contact (e.g. [0.28, 0.42]: "
                                  "the paper's 0.35 +- 20 %, steel on aluminium, dry)")
    cutting_coefficients: Scatter = _scatter("every cutting-force coefficient (0.15-0.25 from a survey)")
    spindle_frequency: Scatter = _scatter("every spindle-tool mode's natural frequency")
    spindle_stiffness: Scatter = _scatter("every spindle-tool mode's stiffness")
    spindle_damping_ratio: Scatter = _scatter("every spindle-tool mode's damping ratio")
    contact_stiffness: Scatter = _scatter("every contact's stiffness (the fixture modes' stiffness)")
    fixture_damping_ratio: Scatter = _scatter("the fixture modes' damping (Rayleigh alpha and beta together)")
    clamp_force_accuracy: Union[float, list[float]] = Field(
        default=0.0, description="relative accuracy of the actuators' force (one for all clamps, or one per clamp): "
                                 "the certificate holds at F (1 - accuracy)")
    density: Scatter = _scatter("the workpiece density (its mass)")
    samples: int = Field(default=24, ge=0, le=4096, description="quasi-random scenarios the worst-case search "
                                                                "tries besides the corners")

    @field_validator("friction_coefficient")
    @classmethod
    def _friction_range(cls, mu):
        if mu is None:
            return mu
        if mu[0] > mu[1]:
            raise ValueError(f"lower {mu[0]:g} > upper {mu[1]:g}: give [low, high]")
        if mu[0] <= 0:
            raise ValueError(f"the range reaches {mu[0]:g}: without static friction no clamp force holds the "
                             "workpiece against a tangential cutting force, so the answer cannot exist; give a lower "
                             "bound > 0")
        if mu[1] > 5:
            raise ValueError(f"upper {mu[1]:g} is not a friction coefficient (at most 5; a percentage? write 0.25 "
                             "for 25 %)")
        return mu

    @field_validator("clamp_force_accuracy")
    @classmethod
    def _accuracy(cls, acc):
        for a in (acc if isinstance(acc, list) else [acc]):
            if not 0 <= a < 1:
                hint = " (a percentage? write 0.05 for 5 %)" if a >= 1 else ""
                raise ValueError(f"{a:g} is not a relative accuracy in [0, 1){hint}")
        return acc

    def is_exact(self) -> bool:
        """No input is uncertain (the deterministic answer)."""
        acc = self.clamp_force_accuracy
        return (self.friction_coefficient is None and not any(
            (self.cutting_coefficients, self.spindle_frequency, self.spindle_stiffness, self.spindle_damping_ratio,
             self.contact_stiffness, self.fixture_damping_ratio, self.density))
            and not any(acc if isinstance(acc, list) else [acc]))


class ConfigSpec(Strict):
    name: str = Field(default="", description="label only")
    description: str = Field(default="", description="label only")
    workpiece: WorkpieceSpec = Field(description="block, material and model")
    fixture: FixtureSpec = Field(description="elements, contacts and clamp forces")
    gravity: bool = Field(default=True, description="gravity along -z at the current centre of mass")
    tool: ToolSpec = Field(description="the cutter")
    cutting: CuttingSpec = Field(description="cutting conditions")
    cutting_coefficients: CoefficientsSpec = Field(description="mechanistic cutting-force coefficients")
    tool_path: Optional[ToolPathSpec] = Field(default=None, description="the built-in stripe generator: the "
                                              "pocket and its passes (or gcode)")
    gcode: Optional[GcodeSpec] = Field(default=None, description="a G-code program as the tool path (or "
                                       "tool_path)")
    spindle: SpindleSpec = Field(description="spindle-tool dynamics")
    fixture_damping: DampingSpec = Field(description="Rayleigh damping of the fixtured workpiece")
    optimizer: OptimizerSpec = Field(default=OptimizerSpec(), description="optimiser settings (Table 5)")
    analysis: AnalysisSpec = Field(default=AnalysisSpec(), description="analysis settings")
    uncertainty: Optional[UncertaintySpec] = Field(default=None, description="uncertain inputs: the answer is "
                                                   "certified over the set (docs/robustness.md); omitted: exact")

    @model_validator(mode="after")
    def _one_tool_path(self):
        if (self.tool_path is None) == (self.gcode is None):
            raise ValueError("give the tool path either as tool_path (the stripe generator) or as gcode (a "
                             "program), exactly one of them")
        fields = ("feed_rate_mm_per_s", "axial_depth_mm", "radial_depth_mm", "milling")
        if self.tool_path is not None:
            missing = [f"cutting.{f}" for f in fields[:3] if getattr(self.cutting, f) is None]
            if missing:
                raise ValueError(f"{', '.join(missing)}: required with tool_path (the stripe generator)")
        else:
            given = [f"cutting.{f}" for f in fields if getattr(self.cutting, f) is not None]
            if given:
                raise ValueError(f"{', '.join(given)}: not used with gcode (the program's F, the in-process "
                                 "workpiece and M3/M4 give them): remove")
        return self
