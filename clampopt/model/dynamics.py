"""Fixture–workpiece dynamics (docs/model.md Section 4, paper eqs. (1), (2)).

Rigid workpiece: six degrees of freedom ``q = (u, theta)`` at the current centre of mass,
``M = diag(m I3, J_G)``, contact springs linearised at the static preloads,
``K = sum_i sum_j k_ij g_ij g_ij^T`` with ``g_ij = [e_ij ; (p_i - r_G) x e_ij]``, Rayleigh
damping ``C = alpha M + beta K``. The spindle–tool is one oscillator per axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from clampopt.model.fixture import Fixture, wrench_matrix
from clampopt.model.geometry import MassProperties


@dataclass(frozen=True)
class RayleighDamping:
    """C = alpha M + beta K; modal ratio zeta(omega) = alpha / (2 omega) + beta omega / 2."""

    alpha_per_s: float
    beta_s: float

    @classmethod
    def from_ratios(cls, f1_hz: float, zeta1: float, f2_hz: float, zeta2: float) -> "RayleighDamping":
        """Solve zeta_k = alpha/(2 w_k) + beta w_k / 2 at two frequencies (done once, so damping
        does not jump between candidate clamp forces)."""
        w1, w2 = 2 * np.pi * f1_hz, 2 * np.pi * f2_hz
        a = np.array([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]])
        alpha, beta = np.linalg.solve(a, [zeta1, zeta2])
        return cls(float(alpha), float(beta))

    def ratio(self, omega_rad_per_s):
        w = np.asarray(omega_rad_per_s, float)
        with np.errstate(divide="ignore"):
            return self.alpha_per_s / (2 * w) + self.beta_s * w / 2


@dataclass(frozen=True)
class SpindleAxis:
    """One spindle–tool oscillator m x'' + c x' + k x = F (eq. (2))."""

    axis: str
    natural_frequency_hz: float
    stiffness_n_per_m: float
    damping_ratio: float

    @property
    def omega_rad_per_s(self) -> float:
        return 2 * np.pi * self.natural_frequency_hz

    @property
    def mass_kg(self) -> float:
        return self.stiffness_n_per_m / self.omega_rad_per_s**2

    @property
    def damping_n_s_per_m(self) -> float:
        return 2 * self.damping_ratio * np.sqrt(self.stiffness_n_per_m * self.mass_kg)

    def frf_m_per_n(self, omega_rad_per_s):
        """Receptance 1 / (k - m w^2 + i c w)."""
        w = np.asarray(omega_rad_per_s, float)
        return 1.0 / (self.stiffness_n_per_m - self.mass_kg * w * w + 1j * self.damping_n_s_per_m * w)


@dataclass(frozen=True)
class RigidModel:
    """Linearised rigid fixture–workpiece model about the current centre of mass."""

    mass_matrix: np.ndarray  # (6,6) kg, kg m^2
    stiffness_matrix: np.ndarray  # (6,6)
    damping_matrix: np.ndarray  # (6,6)
    center_of_mass_m: np.ndarray
    wrench: np.ndarray  # (6, 3 n_c): local contact force -> generalised force; transpose: motion -> d_i
    contact_stiffness_n_per_m: np.ndarray  # (n_c, 3)

    @property
    def n_dof(self) -> int:
        return 6


def mass_matrix(mass: MassProperties) -> np.ndarray:
    """M = diag(m I3, J_G)."""
    m = np.zeros((6, 6))
    m[:3, :3] = mass.mass_kg * np.eye(3)
    m[3:, 3:] = mass.inertia_kg_m2
    return m


def contact_stiffness_matrix(wrench: np.ndarray, contact_stiffness_n_per_m: np.ndarray) -> np.ndarray:
    """K = sum_ij k_ij g_ij g_ij^T = W diag(k) W^T (docs/model.md Section 4)."""
    k = np.asarray(contact_stiffness_n_per_m, float).ravel()
    return (wrench * k) @ wrench.T


def rigid_model(fixture: Fixture, mass: MassProperties, contact_stiffness_n_per_m: np.ndarray,
                damping: RayleighDamping) -> RigidModel:
    """Assemble M, K, C of the rigid workpiece on its linearised contact springs."""
    w = wrench_matrix(fixture.positions_m, fixture.frames, mass.center_of_mass_m)
    m = mass_matrix(mass)
    k = contact_stiffness_matrix(w, contact_stiffness_n_per_m)
    c = damping.alpha_per_s * m + damping.beta_s * k
    return RigidModel(m, k, c, mass.center_of_mass_m.copy(), w, np.asarray(contact_stiffness_n_per_m, float))


@dataclass(frozen=True)
class Modes:
    """Undamped modes, the one type for the rigid model and the meshed workpiece: natural
    frequencies (ascending; ``sign(w^2) sqrt|w^2| / 2 pi``), mass-normalised shapes as ROWS
    (``shapes @ M @ shapes.T = I``), and, once the fixture is known, the Rayleigh damping ratios
    and the contact participation (None for a bare eigen-solution, :func:`clampopt.fe.mesh.modes`)."""

    frequencies_hz: np.ndarray  # (K,)
    damping_ratio: np.ndarray | None  # (K,)
    shapes: np.ndarray  # (K, n_dof), phi^T M phi = 1
    contact_participation: np.ndarray | None  # (K, n_c, 3), strain-energy share, sums to 1 per mode


def contact_participation(wrench: np.ndarray, contact_stiffness_n_per_m: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """Strain-energy share of each contact spring in each mode:
    ``k_ij (g_ij . phi)^2 / sum_ij k_ij (g_ij . phi)^2``."""
    k = np.asarray(contact_stiffness_n_per_m, float)
    d = shapes @ wrench  # (K, 3 n_c) local contact displacements per unit modal amplitude
    e = d * d * k.ravel()[None, :]
    total = e.sum(axis=1, keepdims=True)
    return (e / np.where(total > 0, total, 1.0)).reshape(shapes.shape[0], k.shape[0], 3)


def rigid_modes(model: RigidModel, damping: RayleighDamping, n_modes: int = 6) -> Modes:
    """Generalised eigenproblem K phi = w^2 M phi of the rigid model (dense, 6x6)."""
    w2, vec = scipy.linalg.eigh(model.stiffness_matrix, model.mass_matrix)
    w2 = np.maximum(w2, 0.0)
    order = np.argsort(w2)[:n_modes]
    omega = np.sqrt(w2[order])
    shapes = vec[:, order].T
    # sign convention: largest component positive
    idx = np.argmax(np.abs(shapes), axis=1)
    shapes = shapes * np.sign(shapes[np.arange(len(idx)), idx])[:, None]
    return Modes(
        frequencies_hz=omega / (2 * np.pi),
        damping_ratio=damping.ratio(omega),
        shapes=shapes,
        contact_participation=contact_participation(model.wrench, model.contact_stiffness_n_per_m, shapes),
    )


def describe_rigid_mode(shape: np.ndarray, length_scale_m: float = 0.15) -> str:
    """Dominant motion of a rigid mode, e.g. 'x translation' or 'rotation about z'."""
    v = np.concatenate([shape[:3], shape[3:] * length_scale_m])
    names = ["x translation", "y translation", "z translation", "rotation about x", "rotation about y",
             "rotation about z"]
    share = v * v / np.sum(v * v)
    top = np.argsort(share)[::-1]
    text = f"{names[top[0]]} {100 * share[top[0]]:.0f}%"
    if share[top[1]] > 0.15:
        text += f" + {names[top[1]]} {100 * share[top[1]]:.0f}%"
    return text
