"""The loaded case: one configuration converted to SI, the object every solver takes.

``Case`` bundles the configuration's text (for the digest written into every result), the
validated schema it was parsed into (``spec``, machinists' units, kept for re-validation by
:func:`clampopt.io.config.modified` and for display) and the SI objects built from it once
at load (:mod:`clampopt.io.build`): the workpiece with its material and tool path, the
fixture with its contact laws, the cutting conditions, gravity, damping, the spindle, the
analysis settings and the optimiser settings. Library code reads the SI objects only
(``case.analysis.sample_spacing_m``), never ``case.spec``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from clampopt.model.dynamics import RayleighDamping, SpindleAxis
from clampopt.model.fixture import Fixture
from clampopt.model.geometry import ToolPath, Workpiece

if TYPE_CHECKING:
    from clampopt.io.schema import ConfigSpec, OptimizerSpec
    from clampopt.model.uncertainty import UncertaintySet


#: standard gravity (m/s^2): the weight of the workpiece, an accelerance given in g
STANDARD_GRAVITY_M_PER_S2 = 9.80665

@dataclass(frozen=True)
class Cutting:
    """Cutting conditions and coefficients (SI)."""

    spindle_speed_rpm: float
    feed_rate_m_per_s: float
    axial_depth_m: float
    radial_depth_m: float
    down_milling: bool
    diameter_m: float
    flutes: int
    helix_angle_rad: float
    helix_model: bool
    helix_slices: int
    runout_m: np.ndarray  # (flutes,)
    k_tc_pa: float
    k_rc_pa: float
    k_ac_pa: float
    k_te_n_per_m: float
    k_re_n_per_m: float
    k_ae_n_per_m: float

    @property
    def tooth_period_s(self) -> float:
        return 60.0 / (self.flutes * self.spindle_speed_rpm)

    @property
    def tooth_frequency_hz(self) -> float:
        return 1.0 / self.tooth_period_s

    @property
    def feed_per_tooth_m(self) -> float:
        return self.feed_rate_m_per_s * self.tooth_period_s


@dataclass(frozen=True)
class Material:
    """The workpiece material (SI): mass density, elastic constants, yield strength."""

    density_kg_per_m3: float
    youngs_modulus_pa: float
    poisson_ratio: float
    yield_strength_pa: float
    damping_ratio: float = 0.003  # of the workpiece's own elastic deformation (flexible model)


@dataclass(frozen=True)
class FlexibleAnalysis:
    """Finite-element workpiece settings (SI): element size, contact patch, modes kept."""

    element_size_m: float
    patch_half_size_m: float
    modes: int
    wall_elements: int = 2  # at least, through the pocket's walls and floor


@dataclass(frozen=True)
class Analysis:
    """Analysis settings (SI). ``criterion`` is the registered name in
    :data:`clampopt.registry.CRITERIA` (aliases already resolved)."""

    criterion: str
    sample_spacing_m: float  # tool positions along a pass, start and end included
    steps_per_tooth: int  # time samples a tooth period
    harmonics: int  # spindle harmonics of the steady-state response
    modes: int  # rigid-body modes reported by the modal analysis
    revolutions: int  # nonlinear time-domain simulation length
    friction_facets: int  # inscribed friction-cone polygon of the restraint check
    chatter_method: str  # registered name in clampopt.registry.CHATTER_METHODS
    chatter_intervals: int  # discretisation intervals a tooth period
    chatter_decides: bool  # analysis.chatter: decide (chatter makes a candidate unstable) | report
    lobes_min_rpm: float
    lobes_max_rpm: float
    lobes_speeds: int
    flexible: FlexibleAnalysis


@dataclass(frozen=True)
class Case:
    """A loaded configuration: its text, the validated spec and the SI objects."""

    source: str
    text: str
    spec: "ConfigSpec"
    workpiece: Workpiece
    material: Material
    workpiece_model: str  # registered name in clampopt.registry.WORKPIECE_MODELS
    fixture: Fixture
    cutting: Cutting
    gravity_m_per_s2: float
    damping: RayleighDamping
    spindle: tuple[SpindleAxis, ...]
    analysis: Analysis
    optimizer: "OptimizerSpec"  # = clampopt.study.optimize.Settings (forces in N already)
    uncertainty: "UncertaintySet | None" = None  # the uncertain inputs (None: exact)
    measured_sha256: tuple = ()  # (spindle axis, SHA-256 of its measured FRF file) pairs

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def stem(self) -> str:
        return Path(self.source).stem

    @property
    def tool_path(self) -> ToolPath:
        return self.workpiece.tool_path

    def resolve_pass(self, which: str | int) -> int:
        """'first', 'last' or a 1-based number -> pass index (ValueError naming the ``pass``
        field if out of range)."""
        n = self.workpiece.tool_path.n_passes
        if isinstance(which, str):
            w = which.strip().lower()
            if w == "first":
                return 1
            if w == "last":
                return n
            try:
                which = int(w)
            except ValueError:
                raise ValueError(f"pass {which!r}: use first, last or a number in 1..{n}") from None
        if not 1 <= int(which) <= n:
            raise ValueError(f"pass {which}: this tool path has passes 1..{n}")
        return int(which)
