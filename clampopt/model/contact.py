"""Contact and fixture-element stiffness (docs/model.md Section 2, paper eqs. (13)-(15), (21), (22)).

The seam every solver uses is :class:`ContactLaws`: the contacts of a fixture, each with
the law of its element (a class of :mod:`clampopt.model.contact_laws` registered in
``clampopt.registry.CONTACT_LAWS``), in the common two-term form

    normal      delta(P)  = kappa P^(2/3) + c_n P            (separation: P = 0 for delta <= 0)
    tangential  delta_j   = Q_j (c0 P^(-1/3) + c_j)          j in {x_i, y_i}

where ``kappa``, ``c0`` are the law's power-law terms (Hertz and Mindlin for a spherical
tip; zero for the linear laws, the flat pad and the measured spring) and ``c_n``, ``c_j``
the sum of the law's own linear compliance, the element's and the workpiece's (in series,
eq. (13)). The scalar helpers below are vectorised over contacts and work in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from clampopt.kernels.contact import series_normal_force  # noqa: F401 (the compiled inverse, re-exported)

#: Length-to-diameter ratio at which a fixture element switches from the short-beam
#: (shear) to the long-beam (bending) lateral stiffness, eq. (15).
LONG_ELEMENT_RATIO = 3.0


def shear_modulus_pa(youngs_modulus_pa, poisson_ratio):
    """G = E / (2 (1 + nu))."""
    return np.asarray(youngs_modulus_pa) / (2.0 * (1.0 + np.asarray(poisson_ratio)))


def effective_modulus_pa(e_w_pa, nu_w, e_f_pa, nu_f):
    """1/E* = (1 - nu_w^2)/E_w + (1 - nu_f^2)/E_f (docs/model.md Section 2)."""
    return 1.0 / ((1.0 - np.square(nu_w)) / e_w_pa + (1.0 - np.square(nu_f)) / e_f_pa)


def effective_radius_m(surface_radius_m, tip_radius_m):
    """R = (1/R_w + 1/R_f)^-1; ``surface_radius_m = inf`` for a flat face."""
    return 1.0 / (1.0 / np.asarray(surface_radius_m, float) + 1.0 / np.asarray(tip_radius_m, float))


def contact_radius_m(normal_force_n, radius_m, modulus_pa):
    """a = (3 P R / (4 E*))^(1/3) (the paper prints it without the cube root)."""
    return np.cbrt(3.0 * np.asarray(normal_force_n) * radius_m / (4.0 * modulus_pa))


def hertz_compliance_coefficient(radius_m, modulus_pa):
    """kappa in delta_z = kappa P^(2/3), kappa = (9 / (16 R E*^2))^(1/3), eq. (22) corrected."""
    return np.cbrt(9.0 / (16.0 * radius_m * np.square(modulus_pa)))


def hertz_approach_m(normal_force_n, radius_m, modulus_pa):
    """Normal approach delta_z = (9 P^2 / (16 R E*^2))^(1/3) = a^2 / R."""
    p = np.maximum(np.asarray(normal_force_n, float), 0.0)
    return hertz_compliance_coefficient(radius_m, modulus_pa) * np.cbrt(p * p)


def hertz_force_n(approach_m, radius_m, modulus_pa):
    """Inverse Hertz law P = (4/3) E* sqrt(R) delta^(3/2); zero for delta <= 0."""
    d = np.maximum(np.asarray(approach_m, float), 0.0)
    return 4.0 / 3.0 * modulus_pa * np.sqrt(radius_m) * d * np.sqrt(d)


def hertz_normal_stiffness_n_per_m(normal_force_n, radius_m, modulus_pa):
    """k_zc = dP/d(delta) = (6 E*^2 R P)^(1/3) = 2 E* a, eq. (14)."""
    p = np.maximum(np.asarray(normal_force_n, float), 0.0)
    return np.cbrt(6.0 * np.square(modulus_pa) * radius_m * p)


def hertz_complementary_energy_j(normal_force_n, radius_m, modulus_pa):
    """int_0^P delta_z dP = (3/5) kappa P^(5/3), the Hertz term of eq. (16)."""
    p = np.maximum(np.asarray(normal_force_n, float), 0.0)
    return 0.6 * hertz_compliance_coefficient(radius_m, modulus_pa) * p * np.cbrt(p * p)


def mindlin_compliance_factor(g_w_pa, nu_w, g_f_pa, nu_f):
    """(2 - nu_w)/G_w + (2 - nu_f)/G_f, the Mindlin sum of eq. (14) (the paper repeats the
    workpiece term; the second term is the element's)."""
    return (2.0 - nu_w) / g_w_pa + (2.0 - nu_f) / g_f_pa


def mindlin_tangential_stiffness_n_per_m(normal_force_n, radius_m, modulus_pa, mindlin_factor):
    """k_tc = 8 a / ((2 - nu_w)/G_w + (2 - nu_f)/G_f), eq. (14)."""
    return 8.0 * contact_radius_m(np.maximum(normal_force_n, 0.0), radius_m, modulus_pa) / mindlin_factor


def mindlin_compliance_coefficient(radius_m, modulus_pa, mindlin_factor):
    """c0 in 1/k_tc = c0 P^(-1/3)."""
    return mindlin_factor / (8.0 * np.cbrt(3.0 * radius_m / (4.0 * modulus_pa)))


def element_stiffness_n_per_m(youngs_modulus_pa, poisson_ratio, diameter_m, length_m):
    """Fixture element as a cylindrical cantilever, eq. (15).

    Returns ``(lateral, axial)``: axial ``E A / L``; lateral ``3 E I / L^3`` with the area
    moment ``I = pi d^4 / 64`` when ``L/d >= 3``, else the short-beam ``3 G A / (4 L)``.
    """
    e = np.asarray(youngs_modulus_pa, float)
    d = np.asarray(diameter_m, float)
    length = np.asarray(length_m, float)
    area = np.pi * d * d / 4.0
    inertia = np.pi * d**4 / 64.0
    g = shear_modulus_pa(e, poisson_ratio)
    long_beam = length / d >= LONG_ELEMENT_RATIO
    lateral = np.where(long_beam, 3.0 * e * inertia / length**3, 3.0 * g * area / (4.0 * length))
    axial = e * area / length
    return lateral, axial


def series_stiffness(*stiffnesses):
    """k = (sum 1/k_j)^-1, eq. (13); ``inf`` entries (rigid parts) drop out, zeros give 0."""
    with np.errstate(divide="ignore"):
        compliance = sum(1.0 / np.asarray(k, float) for k in stiffnesses)
        return 1.0 / compliance


def yield_force_n(yield_strength_pa, radius_m, modulus_pa):
    """P_y = (pi S_y)^3 (3R / (4E*))^2: the force at which the mean Hertz pressure
    P/(pi a^2) reaches S_y, eq. (21)."""
    return (np.pi * yield_strength_pa) ** 3 * np.square(3.0 * radius_m / (4.0 * modulus_pa))



def _power_term(coefficient, p13, exponent_factor=1.0):
    """``exponent_factor * coefficient / P^(1/3)``, zero where the law has no power term
    (``coefficient = 0``, also at ``P = 0``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(coefficient > 0.0, exponent_factor * coefficient / p13, 0.0)


@dataclass(frozen=True)
class ContactLaws:
    """The contacts of a fixture and their laws, arrays of length n_c (SI), docs/model.md Section 2.

    Normal: ``delta(P) = kappa P^(2/3) + P c_n`` (``kappa = normal_power_compliance``,
    ``c_n = normal_linear_compliance_m_per_n``). Tangential along local axis j:
    ``delta_j = Q_j (c0 P^(-1/3) + c_j)`` (``c0 = tangential_power_compliance``,
    ``c_j = tangential_linear_compliance_m_per_n[:, j]``). The linear compliances are the
    series sums of the law's own (``law_compliance_m_per_n``), the element's and the
    workpiece's compliance.
    """

    law_names: tuple[str, ...]
    radius_m: np.ndarray  # effective contact radius (Hertz R, pad radius a); nan for a spring
    modulus_pa: np.ndarray  # effective modulus E*; nan for a spring
    normal_power_compliance: np.ndarray  # kappa, m / N^(2/3) (0: linear law)
    tangential_power_compliance: np.ndarray  # c0, m / N^(2/3) (0: linear law)
    law_compliance_m_per_n: np.ndarray  # (n_c, 3): the law's own linear compliance along x_i, y_i, z_i
    normal_linear_compliance_m_per_n: np.ndarray  # law + 1/k_zf + 1/k_zw
    tangential_linear_compliance_m_per_n: np.ndarray  # (n_c, 2): law + 1/k_tf + 1/k_w(x, y)
    element_stiffness_n_per_m: np.ndarray  # (n_c, 3): lateral, lateral, axial (inf: in the law)
    workpiece_stiffness_n_per_m: np.ndarray  # (n_c, 3), inf = rigid workpiece
    friction_coefficient: np.ndarray
    yield_force_n: np.ndarray  # the law's yield limit P_y (inf: none)

    @property
    def n_contacts(self) -> int:
        return int(self.friction_coefficient.shape[0])

    def normal_approach_m(self, normal_force_n):
        """Total normal approach of the series chain at force P (>= 0)."""
        p = np.maximum(np.asarray(normal_force_n, float), 0.0)
        return self.normal_power_compliance * np.cbrt(p * p) + p * self.normal_linear_compliance_m_per_n

    def normal_force_n(self, approach_m):
        """Inverse of :meth:`normal_approach_m` (contacts on the last axis); 0 when the
        approach is lost. See :func:`clampopt.kernels.contact.series_normal_force`."""
        d = np.asarray(approach_m, float)
        shape = np.broadcast_shapes(d.shape, self.normal_power_compliance.shape)
        flat = np.ascontiguousarray(np.broadcast_to(d, shape)).reshape(-1, shape[-1])
        return series_normal_force(flat, self.normal_power_compliance,
                                   self.normal_linear_compliance_m_per_n).reshape(shape)

    def tangential_compliance_m_per_n(self, normal_force_n):
        """(..., n_c, 2) tangential compliance ``c0 P^(-1/3) + c_j`` at normal force P."""
        p13 = np.cbrt(np.maximum(np.asarray(normal_force_n, float), 0.0))
        return _power_term(self.tangential_power_compliance, p13)[..., None] + self.tangential_linear_compliance_m_per_n

    def normal_stiffness_n_per_m(self, normal_force_n):
        """dP/d(delta) = 1 / ((2/3) kappa P^(-1/3) + c_n) (contacts on the last axis); 0 at
        P = 0 for the Hertz law."""
        p13 = np.cbrt(np.maximum(np.asarray(normal_force_n, float), 0.0))
        with np.errstate(divide="ignore"):
            return 1.0 / (_power_term(self.normal_power_compliance, p13, 2.0 / 3.0)
                          + self.normal_linear_compliance_m_per_n)

    def stiffness_n_per_m(self, normal_force_n):
        """Linearised series stiffness (n_c, 3) along x_i, y_i, z_i at preload P, eq. (13)."""
        p = np.maximum(np.asarray(normal_force_n, float), 0.0)
        with np.errstate(divide="ignore"):
            kt = 1.0 / self.tangential_compliance_m_per_n(p)
        return np.concatenate([kt, self.normal_stiffness_n_per_m(p)[..., None]], axis=-1)

    def complementary_energy_j(self, forces) -> np.ndarray:
        """Per-contact complementary energy, eq. (16): ``3/5 kappa P^(5/3) + c_n P^2 / 2 +
        sum_j Q_j^2 (c0 P^(-1/3) + c_j) / 2`` for local forces (..., n_c, 3) = (Q_x, Q_y, P)."""
        x = np.asarray(forces, float)
        q, p = x[..., :2], np.maximum(x[..., 2], 0.0)
        p13 = np.cbrt(p)
        normal = 0.6 * self.normal_power_compliance * p * p13 * p13 + 0.5 * p * p * self.normal_linear_compliance_m_per_n
        return normal + 0.5 * np.sum(q * q * self.tangential_compliance_m_per_n(p), axis=-1)

    def with_workpiece_stiffness(self, workpiece_stiffness_n_per_m) -> "ContactLaws":
        """The same contacts with another workpiece local stiffness k_w (n_c, 3)."""
        kw = np.broadcast_to(np.asarray(workpiece_stiffness_n_per_m, float), (self.n_contacts, 3)).copy()
        return _with_series(self, kw)


def _with_series(laws: ContactLaws, kw: np.ndarray) -> ContactLaws:
    """``laws`` with the linear series compliances recomputed for workpiece stiffness ``kw``."""
    kf = laws.element_stiffness_n_per_m
    with np.errstate(divide="ignore"):
        series = laws.law_compliance_m_per_n + 1.0 / kf + 1.0 / kw
    return replace(laws, normal_linear_compliance_m_per_n=series[:, 2].copy(),
                   tangential_linear_compliance_m_per_n=series[:, :2].copy(), workpiece_stiffness_n_per_m=kw)


def contact_laws(laws, workpiece_stiffness_n_per_m, friction_coefficient) -> ContactLaws:
    """:class:`ContactLaws` of contacts with the given law objects (one a contact, see
    :mod:`clampopt.model.contact_laws`), workpiece stiffness (n_c, 3) and friction."""
    n = len(laws)
    kw = np.broadcast_to(np.asarray(workpiece_stiffness_n_per_m, float), (n, 3)).copy()
    col = lambda attr: np.array([getattr(law, attr) for law in laws], float)  # noqa: E731
    proto = ContactLaws(
        law_names=tuple(law.name for law in laws),
        radius_m=col("radius_m"),
        modulus_pa=col("modulus_pa"),
        normal_power_compliance=col("normal_power_compliance"),
        tangential_power_compliance=col("tangential_power_compliance"),
        law_compliance_m_per_n=np.array([law.law_compliance_m_per_n for law in laws], float).reshape(n, 3),
        normal_linear_compliance_m_per_n=np.zeros(n),
        tangential_linear_compliance_m_per_n=np.zeros((n, 2)),
        element_stiffness_n_per_m=np.array([law.element_stiffness_n_per_m for law in laws], float).reshape(n, 3),
        workpiece_stiffness_n_per_m=kw,
        friction_coefficient=np.broadcast_to(np.asarray(friction_coefficient, float), (n,)).copy(),
        yield_force_n=col("yield_force_n"),
    )
    return _with_series(proto, kw)
