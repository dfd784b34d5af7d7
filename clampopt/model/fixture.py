"""Fixture layout: contact frames, contact wrenches and the deterministic-location check
(docs/model.md Section 1).

Contact ``i`` has a point ``p_i`` on the workpiece surface and a unit normal ``n_i``
pointing into the workpiece. Its local frame is ``(x_i, y_i, z_i) = (t1, t2, n)`` with
``t1 = unit(n x e_x)`` (``unit(n x e_y)`` when ``n`` is parallel to ``e_x``) and
``t2 = n x t1``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from clampopt.model.contact import ContactLaws


def contact_frame(normal) -> np.ndarray:
    """Rows ``x_i, y_i, z_i`` of the local contact frame for inward normal ``n``."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    t1 = np.cross(n, [1.0, 0.0, 0.0])
    if np.linalg.norm(t1) < 1e-9:
        t1 = np.cross(n, [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return np.stack([t1, t2, n])


def contact_frames(normals) -> np.ndarray:
    """Stacked :func:`contact_frame` for (n_c, 3) normals -> (n_c, 3, 3)."""
    return np.stack([contact_frame(n) for n in np.asarray(normals, float)])


def wrench_matrix(positions_m, frames, reference_m) -> np.ndarray:
    """Generalised force of unit local contact forces, (6, 3 n_c).

    Column ``3 i + j`` is ``[e_ij ; (p_i - r) x e_ij]`` with ``e_ij`` the ``j``-th local
    axis of contact ``i`` and moments about ``reference_m``. The same matrix transposed maps
    a small rigid motion ``(u, theta)`` of the reference point to local contact
    displacements ``d_i`` (docs/model.md Section 1 and 4)."""
    p = np.asarray(positions_m, float) - np.asarray(reference_m, float)
    e = np.asarray(frames, float)  # (n, 3 axes, 3 comps)
    forces = e.reshape(-1, 3)
    arms = np.repeat(p, 3, axis=0)
    moments = np.cross(arms, forces)
    return np.vstack([forces.T, moments.T])


def normal_wrenches(positions_m, normals, reference_m, length_scale_m: float = 1.0) -> np.ndarray:
    """Normal wrenches ``[n_i ; (p_i - r) x n_i / s]`` as rows (n, 6), moments scaled by a
    length ``s`` so the rank test is dimensionless."""
    p = np.asarray(positions_m, float) - np.asarray(reference_m, float)
    n = np.asarray(normals, float)
    return np.hstack([n, np.cross(p, n) / length_scale_m])


def free_motions(positions_m, normals, reference_m, length_scale_m: float, tol: float = 1e-8) -> np.ndarray:
    """Rigid motions (twists ``[v ; omega s]``, rows) that no locator normal resists.

    A twist ``(v, omega)`` moves contact ``i`` normally by ``n_i . (v + omega x p_i)``; the
    locators locate the workpiece deterministically (3-2-1) when only the zero twist gives
    zero at every locator, i.e. when the normal wrenches have rank 6."""
    w = normal_wrenches(positions_m, normals, reference_m, length_scale_m)
    _, s, vt = np.linalg.svd(w, full_matrices=True)
    s_full = np.zeros(6)
    s_full[: len(s)] = s
    scale = max(s_full.max(), 1e-300)
    return vt[s_full <= tol * scale]


def describe_twist(twist, reference_m, length_scale_m: float) -> str:
    """Human-readable description of a free rigid motion."""
    t = np.asarray(twist, float)
    t = t * np.sign(t[np.argmax(np.abs(t))])  # sign convention: largest component positive
    t = np.where(np.abs(t) < 1e-9 * np.abs(t).max(), 0.0, t)
    v = t[:3]
    w = t[3:] / length_scale_m
    ref = np.asarray(reference_m, float)
    if np.linalg.norm(w) * length_scale_m < 1e-6 * max(np.linalg.norm(v), 1e-300):
        d = v / np.linalg.norm(v)
        return f"translation along ({d[0]:+.3g}, {d[1]:+.3g}, {d[2]:+.3g})"
    axis = w / np.linalg.norm(w)
    # point on the instantaneous axis closest to the reference: v = -omega x (p - ref)
    point = ref + np.cross(w, v) / np.dot(w, w)
    pitch = np.dot(w, v) / np.dot(w, w)
    text = (
        f"rotation about the axis ({axis[0]:+.3g}, {axis[1]:+.3g}, {axis[2]:+.3g}) through "
        f"({point[0] * 1e3:.4g}, {point[1] * 1e3:.4g}, {point[2] * 1e3:.4g}) mm"
    )
    if abs(pitch) > 1e-9:
        text += f" with pitch {pitch * 1e3:.3g} mm/rad"
    return text


@dataclass(frozen=True)
class Fixture:
    """The fixture as the solvers see it (SI). Contacts: locators first, then clamps."""

    names: tuple[str, ...]
    n_locators: int
    positions_m: np.ndarray  # (n_c, 3)
    normals: np.ndarray  # (n_c, 3)
    frames: np.ndarray  # (n_c, 3, 3), rows x_i, y_i, z_i
    laws: ContactLaws
    nominal_clamp_forces_n: np.ndarray  # (n_clamps,)
    enforce_yield: bool
    min_locator_force_n: float
    clamp_min_force_n: np.ndarray | None = None  # (n_clamps,) actuator minimum, nan: the optimiser's bound
    clamp_max_force_n: np.ndarray | None = None  # (n_clamps,) actuator maximum, nan: the optimiser's bound
    clamp_piston_area_m2: np.ndarray | None = None  # (n_clamps,) hydraulic piston area, nan: none

    def clamp_bounds(self, lower_n, upper_n) -> tuple[np.ndarray, np.ndarray]:
        """Per-clamp force range: each clamp's ``min_force_n`` / ``max_force_n`` where given,
        else the optimiser's ``lower_n`` / ``upper_n``."""
        n = self.n_clamps
        lo = np.broadcast_to(np.asarray(lower_n, float), (n,)).copy()
        hi = np.broadcast_to(np.asarray(upper_n, float), (n,)).copy()
        if self.clamp_min_force_n is not None:
            lo = np.where(np.isnan(self.clamp_min_force_n), lo, self.clamp_min_force_n)
        if self.clamp_max_force_n is not None:
            hi = np.where(np.isnan(self.clamp_max_force_n), hi, self.clamp_max_force_n)
        return lo, np.maximum(hi, lo)

    def capped_clamps(self, clamp_forces_n, tol: float = 1e-6) -> list[str]:
        """'C1 at its max_force_n 500 N' for every clamp at its actuator maximum."""
        if self.clamp_max_force_n is None:
            return []
        f = np.asarray(clamp_forces_n, float)
        return [f"{n} at its max_force_n {u:g} N" for n, u, x in zip(self.clamp_names, self.clamp_max_force_n, f)
                if np.isfinite(u) and x >= u * (1 - tol)]

    @property
    def has_piston_area(self) -> bool:
        """Some clamp has a hydraulic piston area (results then give supply pressures)."""
        return self.clamp_piston_area_m2 is not None and bool(np.any(np.isfinite(self.clamp_piston_area_m2)))

    def supply_pressure_bar(self, clamp_forces_n) -> np.ndarray:
        """Hydraulic supply pressure ``F / A`` per clamp (bar; nan without a piston area)."""
        if self.clamp_piston_area_m2 is None:
            return np.full(self.n_clamps, np.nan)
        return np.asarray(clamp_forces_n, float) / self.clamp_piston_area_m2 / 1e5

    @property
    def n_contacts(self) -> int:
        return len(self.names)

    @property
    def n_clamps(self) -> int:
        return self.n_contacts - self.n_locators

    @property
    def clamp_names(self) -> tuple[str, ...]:
        return self.names[self.n_locators:]

    def with_laws(self, laws: ContactLaws) -> "Fixture":
        """The same layout with other contact laws (e.g. another workpiece stiffness)."""
        return replace(self, laws=laws)
