"""The contact laws a fixture element may carry (docs/model.md Section 2), one class a law,
registered in ``clampopt.registry.CONTACT_LAWS`` under the name ``fixture.elements.*.law``
takes in the configuration.

A law object is the law of one contact: built by ``from_element(materials, surface_radius_m,
**element)`` from the element's SI fields (``clampopt.io.build`` converts the ``_mm`` /
``_gpa`` fields of the element spec) and the two materials, it gives the constants of the
common two-term form of :class:`clampopt.model.contact.ContactLaws` (``kappa``, ``c0``,
its own linear compliance, the element's stiffness) and its yield limit. Adding a law is
one class here plus its fields in :class:`clampopt.io.schema.ElementSpec`. The class lists
the element fields it needs (``required``) and may take (``optional``); the schema checks
an element against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from clampopt.model import contact as ct
from clampopt.registry import CONTACT_LAWS


@dataclass(frozen=True)
class MaterialPair:
    """Workpiece and element materials of one contact (SI)."""

    workpiece_modulus_pa: float
    workpiece_poisson: float
    workpiece_yield_pa: float
    element_modulus_pa: float
    element_poisson: float

    @property
    def effective_modulus_pa(self) -> float:
        """E*, Johnson (4.22)."""
        return float(ct.effective_modulus_pa(self.workpiece_modulus_pa, self.workpiece_poisson,
                                             self.element_modulus_pa, self.element_poisson))

    @property
    def mindlin_factor(self) -> float:
        """(2 - nu_w)/G_w + (2 - nu_f)/G_f (m^2/N)."""
        return float(ct.mindlin_compliance_factor(
            ct.shear_modulus_pa(self.workpiece_modulus_pa, self.workpiece_poisson), self.workpiece_poisson,
            ct.shear_modulus_pa(self.element_modulus_pa, self.element_poisson), self.element_poisson))


@dataclass(frozen=True)
class ContactLaw:
    """Constants of one contact's law in the two-term form of :class:`ContactLaws`."""

    name: ClassVar[str] = ""
    required: ClassVar[tuple[str, ...]] = ()
    optional: ClassVar[tuple[str, ...]] = ()
    curved_surface: ClassVar[bool] = False  # the law accepts a curved workpiece face

    radius_m: float  # effective contact radius (nan: none)
    modulus_pa: float  # effective modulus E* (nan: none)
    normal_power_compliance: float  # kappa, m / N^(2/3)
    tangential_power_compliance: float  # c0, m / N^(2/3)
    law_compliance_m_per_n: tuple[float, float, float]  # the law's own linear compliance (x_i, y_i, z_i)
    element_stiffness_n_per_m: tuple[float, float, float]  # lateral, lateral, axial (inf: in the law)
    yield_force_n: float  # inf: no limit


def _element(materials: MaterialPair, body_radius_m: float, length_m: float) -> tuple[float, float, float]:
    """The element body as a cylindrical cantilever, eq. (15): (lateral, lateral, axial)."""
    lateral, axial = ct.element_stiffness_n_per_m(materials.element_modulus_pa, materials.element_poisson,
                                                  2.0 * body_radius_m, length_m)
    return float(lateral), float(lateral), float(axial)


@CONTACT_LAWS.register("spherical-tip", "spherical-tipped element: Hertz contact with Mindlin tangential "
                       "compliance, in series with the element and the workpiece")
@dataclass(frozen=True)
class SphericalTip(ContactLaw):
    """Hertz normal law ``delta = kappa P^(2/3)``, ``kappa = (9/(16 R E*^2))^(1/3)``, eq. (22);
    Mindlin ``k_t = 8 a / ((2-nu_w)/G_w + (2-nu_f)/G_f)``, eq. (14); yield where the mean
    pressure ``P/(pi a^2)`` reaches ``S_y``, eq. (21). ``R = (1/R_w + 1/R_f)^-1``."""

    name: ClassVar[str] = "spherical-tip"
    required: ClassVar[tuple[str, ...]] = ("tip_radius_m", "body_radius_m", "length_m")
    curved_surface: ClassVar[bool] = True

    @classmethod
    def from_element(cls, materials: MaterialPair, *, surface_radius_m: float = math.inf, tip_radius_m: float,
                     body_radius_m: float, length_m: float) -> "SphericalTip":
        r = float(ct.effective_radius_m(surface_radius_m, tip_radius_m))
        e = materials.effective_modulus_pa
        return cls(
            radius_m=r, modulus_pa=e,
            normal_power_compliance=float(ct.hertz_compliance_coefficient(r, e)),
            tangential_power_compliance=float(ct.mindlin_compliance_coefficient(r, e, materials.mindlin_factor)),
            law_compliance_m_per_n=(0.0, 0.0, 0.0),
            element_stiffness_n_per_m=_element(materials, body_radius_m, length_m),
            yield_force_n=float(ct.yield_force_n(materials.workpiece_yield_pa, r, e)),
        )


@CONTACT_LAWS.register("flat-pad", "flat circular pad (rigid flat punch on the workpiece, linear with "
                       "separation), in series with the element and the workpiece")
@dataclass(frozen=True)
class FlatPad(ContactLaw):
    """Rigid flat circular punch of face radius ``a`` on a flat face (Johnson, Contact
    Mechanics, 1985, Section 3.8): ``P = 2 a E* delta`` until separation; tangential
    ``k_t = 8 a / ((2-nu_w)/G_w + (2-nu_f)/G_f)`` (the full-stick Mindlin stiffness of a
    contact of radius ``a``); yield where the mean pressure ``P/(pi a^2)`` reaches ``S_y``,
    ``P_y = S_y pi a^2``. The stress singularity at the punch edge is ignored (it yields
    locally at any load; the mean pressure is the limit of the bulk of the face)."""

    name: ClassVar[str] = "flat-pad"
    required: ClassVar[tuple[str, ...]] = ("pad_radius_m", "body_radius_m", "length_m")

    @classmethod
    def from_element(cls, materials: MaterialPair, *, surface_radius_m: float = math.inf, pad_radius_m: float,
                     body_radius_m: float, length_m: float) -> "FlatPad":
        a = float(pad_radius_m)
        e = materials.effective_modulus_pa
        kt = 8.0 * a / materials.mindlin_factor
        return cls(
            radius_m=a, modulus_pa=e, normal_power_compliance=0.0, tangential_power_compliance=0.0,
            law_compliance_m_per_n=(1.0 / kt, 1.0 / kt, 1.0 / (2.0 * a * e)),
            element_stiffness_n_per_m=_element(materials, body_radius_m, length_m),
            yield_force_n=materials.workpiece_yield_pa * math.pi * a * a,
        )


@CONTACT_LAWS.register("measured-spring", "element of measured normal and tangential stiffness (datasheet "
                       "or test; linear with separation), in series with the workpiece")
@dataclass(frozen=True)
class MeasuredSpring(ContactLaw):
    """Linear springs ``P = k_n delta`` (until separation) and ``Q_j = k_t delta_j``: the
    element's whole stiffness as measured (contact and body), so no element term is added;
    the workpiece's ``k_w`` stays in series. Yield limit: the rated load when given."""

    name: ClassVar[str] = "measured-spring"
    required: ClassVar[tuple[str, ...]] = ("normal_stiffness_n_per_m", "tangential_stiffness_n_per_m")
    optional: ClassVar[tuple[str, ...]] = ("rated_load_n",)

    @classmethod
    def from_element(cls, materials: MaterialPair, *, surface_radius_m: float = math.inf,
                     normal_stiffness_n_per_m: float, tangential_stiffness_n_per_m: float,
                     rated_load_n: float | None = None) -> "MeasuredSpring":
        ct_ = 1.0 / tangential_stiffness_n_per_m
        return cls(
            radius_m=math.nan, modulus_pa=math.nan, normal_power_compliance=0.0, tangential_power_compliance=0.0,
            law_compliance_m_per_n=(ct_, ct_, 1.0 / normal_stiffness_n_per_m),
            element_stiffness_n_per_m=(math.inf, math.inf, math.inf),
            yield_force_n=math.inf if rated_load_n is None else float(rated_load_n),
        )


def build_contact_laws(
    *,
    workpiece_modulus_pa: float,
    workpiece_poisson: float,
    workpiece_yield_pa: float,
    surface_radius_m: np.ndarray,
    element_modulus_pa: np.ndarray,
    element_poisson: np.ndarray,
    tip_radius_m: np.ndarray,
    element_diameter_m: np.ndarray,
    element_length_m: np.ndarray,
    workpiece_stiffness_n_per_m: np.ndarray,
    friction_coefficient: np.ndarray,
) -> ct.ContactLaws:
    """:class:`ContactLaws` of spherical-tipped elements only (all arrays of n_c)."""
    n = np.asarray(tip_radius_m).shape[0]
    laws = [SphericalTip.from_element(
        MaterialPair(workpiece_modulus_pa, workpiece_poisson, workpiece_yield_pa,
                     float(element_modulus_pa[i]), float(element_poisson[i])),
        surface_radius_m=float(surface_radius_m[i]), tip_radius_m=float(tip_radius_m[i]),
        body_radius_m=float(element_diameter_m[i]) / 2, length_m=float(element_length_m[i]))
        for i in range(n)]
    return ct.contact_laws(laws, workpiece_stiffness_n_per_m, friction_coefficient)
