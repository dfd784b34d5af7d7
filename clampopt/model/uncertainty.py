"""Uncertain inputs (docs/robustness.md, docs/model.md 8.7): the set, its scenarios and
the case each scenario makes.

A scenario is one value of every uncertain input, written as factors on the nominal case
(``friction_coefficient`` absolute): the cutting coefficients ``k_c (1 + e_c)``, each spindle
mode's frequency, stiffness and damping ratio, every contact's stiffness (its compliances
divided, its element and workpiece stiffnesses multiplied), the fixture's Rayleigh ``alpha``
and ``beta`` together, the density. The actuators' accuracy is not a scenario input: the
certificate holds at ``F (1 - accuracy)`` in every scenario.

Inputs split by what is known of their effect (docs/model.md 8.7):

* **monotone** ones, fixed at their worst corner: the friction coefficient at its lower
  bound (a smaller friction cone is a subset of the larger one: every slip and restraint
  check that holds at ``mu_low`` holds above it; lift-off does not depend on ``mu``), the
  cutting coefficients at ``1 + e_c`` (the linear checks are affine in the cutting force,
  ``P(t) = P0 + s P_c(t)``, and a minimum over instants of affine functions of ``s`` is
  concave: holding at ``s = 0`` (statics) and at ``1 + e_c`` means holding in between);
* **non-monotone** ones, searched: the spindle and fixture modes (a shifted frequency can
  meet a tooth harmonic or a chatter lobe), the contact stiffness and the density (mass
  moves the frequencies and the gravity preload together).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from clampopt.model.case import Case

#: the non-monotone inputs, in the order of a scenario's vector
SEARCHED = ("spindle_frequency", "spindle_stiffness", "spindle_damping_ratio", "contact_stiffness",
            "fixture_damping_ratio", "density")


@dataclass(frozen=True)
class Scenario:
    """One value of every uncertain input: ``friction_coefficient`` (None: the case's),
    ``cutting_factor`` and the :data:`SEARCHED` factors (1: nominal)."""

    friction_coefficient: float | None = None
    cutting_factor: float = 1.0
    factors: tuple[float, ...] = (1.0,) * len(SEARCHED)

    def describe(self) -> str:
        parts = [] if self.friction_coefficient is None else [f"mu {self.friction_coefficient:.3g}"]
        if self.cutting_factor != 1.0:
            parts.append(f"k_c x{self.cutting_factor:.3f}")
        parts += [f"{n} x{f:.3f}" for n, f in zip(SEARCHED, self.factors) if f != 1.0]
        return ", ".join(parts) or "nominal"

    def record(self) -> dict[str, float]:
        """Every input's value (nan friction: the case's own)."""
        out = {"friction_coefficient": math.nan if self.friction_coefficient is None else self.friction_coefficient,
               "cutting_factor": self.cutting_factor}
        out.update({f"{n}_factor": f for n, f in zip(SEARCHED, self.factors)})
        return out


@dataclass(frozen=True)
class UncertaintySet:
    """The configuration's ``uncertainty`` section (relative scatters as fractions)."""

    friction_range: tuple[float, float] | None
    cutting_scatter: float
    scatter: tuple[float, ...]  # the SEARCHED inputs' relative scatters
    clamp_accuracy: np.ndarray  # (n_clamps,)
    samples: int

    @classmethod
    def from_spec(cls, spec, n_clamps: int) -> "UncertaintySet":
        acc = spec.clamp_force_accuracy
        acc = np.broadcast_to(np.asarray(acc if isinstance(acc, list) else [acc], float), (n_clamps,)).copy()
        return cls(None if spec.friction_coefficient is None else tuple(map(float, spec.friction_coefficient)),
                   float(spec.cutting_coefficients), tuple(float(getattr(spec, n)) for n in SEARCHED), acc,
                   int(spec.samples))

    @property
    def searched(self) -> np.ndarray:
        """Indices (into :data:`SEARCHED`) of the non-monotone inputs that scatter."""
        return np.flatnonzero(np.asarray(self.scatter) > 0)

    def worst_corner(self, factors=None) -> Scenario:
        """The monotone inputs at their worst (friction low, cutting coefficients high) with the
        searched inputs at ``factors`` (default nominal)."""
        mu = None if self.friction_range is None else self.friction_range[0]
        return Scenario(mu, 1.0 + self.cutting_scatter,
                        tuple(factors) if factors is not None else (1.0,) * len(SEARCHED))

    def factors_at(self, unit) -> tuple[float, ...]:
        """The searched inputs' factors at ``unit`` in [-1, 1]^k (k = ``len(searched)``)."""
        f = np.ones(len(SEARCHED))
        f[self.searched] = 1.0 + np.asarray(unit, float) * np.asarray(self.scatter)[self.searched]
        return tuple(float(x) for x in f)

    def draw(self, rng: np.random.Generator) -> Scenario:
        """A scenario drawn uniformly from the whole set (monotone inputs too): the out-of-sample
        validation's draws."""
        mu = None if self.friction_range is None else float(rng.uniform(*self.friction_range))
        cut = 1.0 + self.cutting_scatter * float(rng.uniform(-1, 1))
        return Scenario(mu, cut, self.factors_at(rng.uniform(-1, 1, len(self.searched))))

    def applied_forces_n(self, clamp_forces_n) -> np.ndarray:
        """The least force the actuators deliver when set to ``F``: ``F (1 - accuracy)``."""
        return np.asarray(clamp_forces_n, float) * (1.0 - self.clamp_accuracy)

    @property
    def exact(self) -> bool:
        return (self.friction_range is None and self.cutting_scatter == 0 and not any(self.scatter)
                and not np.any(self.clamp_accuracy))


def perturbed(case: Case, scenario: Scenario) -> Case:
    """``case`` with the inputs of ``scenario`` (module docstring); the nominal scenario gives
    ``case`` itself."""
    if scenario == Scenario():
        return case
    fs, ks, zs, kc, zf, rho = scenario.factors
    fx = case.fixture
    laws = fx.laws
    if scenario.friction_coefficient is not None:
        laws = replace(laws, friction_coefficient=np.full_like(laws.friction_coefficient,
                                                               scenario.friction_coefficient))
    if kc != 1.0:  # every compliance of the series chain / kc, every stiffness x kc
        laws = replace(laws, normal_power_compliance=laws.normal_power_compliance / kc,
                       tangential_power_compliance=laws.tangential_power_compliance / kc,
                       law_compliance_m_per_n=laws.law_compliance_m_per_n / kc,
                       normal_linear_compliance_m_per_n=laws.normal_linear_compliance_m_per_n / kc,
                       tangential_linear_compliance_m_per_n=laws.tangential_linear_compliance_m_per_n / kc,
                       element_stiffness_n_per_m=laws.element_stiffness_n_per_m * kc,
                       workpiece_stiffness_n_per_m=laws.workpiece_stiffness_n_per_m * kc)
    c = scenario.cutting_factor
    cutting = case.cutting if c == 1.0 else replace(
        case.cutting, k_tc_pa=case.cutting.k_tc_pa * c, k_rc_pa=case.cutting.k_rc_pa * c,
        k_ac_pa=case.cutting.k_ac_pa * c, k_te_n_per_m=case.cutting.k_te_n_per_m * c,
        k_re_n_per_m=case.cutting.k_re_n_per_m * c, k_ae_n_per_m=case.cutting.k_ae_n_per_m * c)
    spindle = tuple(replace(ax, natural_frequency_hz=ax.natural_frequency_hz * fs,
                            stiffness_n_per_m=ax.stiffness_n_per_m * ks, damping_ratio=min(ax.damping_ratio * zs, 0.99))
                    for ax in case.spindle)
    damping = replace(case.damping, alpha_per_s=case.damping.alpha_per_s * zf, beta_s=case.damping.beta_s * zf)
    rho_kg = case.material.density_kg_per_m3 * rho
    return replace(case, fixture=fx.with_laws(laws), cutting=cutting, spindle=spindle, damping=damping,
                   material=replace(case.material, density_kg_per_m3=rho_kg),
                   workpiece=replace(case.workpiece, density_kg_per_m3=case.workpiece.density_kg_per_m3 * rho))
