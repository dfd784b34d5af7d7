"""The flexible workpiece in the decision (docs/model.md 4.5): the pass set-up of the checks
on the reduced FE workpiece (:mod:`clampopt.fe.reduction`) instead of the 6-DOF rigid body.

:func:`flexible_pass_setup` returns a :class:`~clampopt.model.response.PassSetup` whose
generalised coordinates are the Craig-Bampton coordinates ``q = [u_b, eta]`` of the mesh at
the start of the pass (passes ``1..k-1`` removed):

* ``mass_matrix``: ``M_r`` updated at each position for the material removed since the pass
  start (:func:`mass_along_pass`); ``stiffness_matrix``: the workpiece's own ``K_r`` (the
  contact springs are added by :func:`~clampopt.model.response.pass_dynamics` at each
  candidate's preloads, as for the rigid body);
* ``wrench`` (r, 3 n_c): ``d = q @ wrench`` are the contacts' local translations;
* ``cut_maps`` (n_pos, 3, r): the workpiece's displacement where the cutting force acts at
  each sampled position (:func:`engaged_points`, the cutter's periphery), so its generalised
  force is ``F @ cut_map`` and the chatter check sees the workpiece's receptance there, which
  varies along the pass;
* ``rigid_coordinates`` (n_pos, r, 6): the rigid-body motions about each position's centre of
  mass, which project the inertial loads on the restraint check's wrench;
* ``problems``: the static problems with the workpiece's compliance between the contacts
  (:meth:`~clampopt.fe.reduction.ReducedWorkpiece.static_compliance`, docs/model.md 3.5) and
  contact laws without the rigid model's series ``k_w`` (the mesh carries the workpiece's
  compliance).

Those points are the reduction's enrichment, so the static response at every sampled
position is exact; the interior modes kept are ``analysis.flexible.modes``, checked against
the frequencies the cut excites (:func:`check_retained_range`).

Material removed along the pass: one mesh (and one reduced model) for the whole pass, the
one at its start; the weight and centre of mass of the equilibrium follow the material
removed along the pass as for the rigid body, and so does the mass matrix, by a rank-6
update whose rigid-body projection is the rigid model's mass matrix at that position
(:func:`mass_along_pass`). Not a cosmetic correction: on the pocket's first pass the stripe
is 0.05 % of the mass, and leaving it out moves the lift-off ratio at the pass end by 1.2 %
(a tooth harmonic close to a fixture mode amplifies the frequency shift). The stiffness and
the weight's load on the mesh (``c`` of the statics) stay the pass start's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
from collections import OrderedDict
from pathlib import Path

import numpy as np

from clampopt.fe.reduction import ReducedWorkpiece, reduce_workpiece
from clampopt.fe import FlexibleInputError
from clampopt.fe.workpiece import flexible_workpiece, mesh_breaks
from clampopt.model.case import Case
from clampopt.model.dynamics import mass_matrix
from clampopt.model.response import PassSetup, pass_setup
from clampopt.model.statics import static_problem

#: reduced workpieces kept in memory (a pass's set-up is built by each check of the pass)
CACHE_SIZE = 8
_CACHE: "OrderedDict[str, ReducedWorkpiece]" = OrderedDict()
#: the cached form's version: a change of the reduction or of its fields makes new keys
CACHE_FORMAT = 3


class ReductionRangeError(FlexibleInputError):
    """The reduced model does not retain the workpiece's modes up to the frequencies the cut
    excites (a setting to raise: ``analysis.flexible.modes``)."""


def rigid_laws_case(case: Case) -> Case:
    """``case`` with the contact laws' series workpiece stiffness ``k_w`` removed: the mesh
    carries the workpiece's compliance."""
    laws = case.fixture.laws.with_workpiece_stiffness(np.inf)
    return dataclasses.replace(case, fixture=case.fixture.with_laws(laws))


def _key(case: Case, pass_index: int, cut_points_m: np.ndarray) -> str:
    """Digest of what the reduction depends on, the density aside
    (:meth:`ReducedWorkpiece.with_density`): the block, the mesh's grid lines, the material
    removed before the pass (:meth:`~clampopt.model.removal.RemovedBoxes.token`), the
    contacts, the elastic constants, the FE settings and the enrichment points; of the format of the cached form and of the code
    that computes it (clampopt's, SciPy's and NumPy's versions: an upgrade makes new keys; the
    cache is never evicted, delete the folder to reclaim it)."""
    import scipy

    from clampopt import __version__

    an = case.analysis.flexible
    mat = case.material  # the elastic constants: density scales exactly, damping and yield do not enter
    block = case.workpiece.block
    removal = case.workpiece.tool_path.removed_before(pass_index).token()  # the material gone: boxes or a Z-map
    geometry = repr((block.lower_m.tobytes(), block.upper_m.tobytes(),
                     mesh_breaks(case, pass_index, an.patch_half_size_m, an.element_size_m),
                     hashlib.sha256(removal).hexdigest(), case.fixture.positions_m.tobytes(),
                     case.fixture.frames.tobytes(), mat.youngs_modulus_pa, mat.poisson_ratio, an,
                     np.ascontiguousarray(cut_points_m, float).tobytes(), CACHE_FORMAT,
                     __version__, scipy.__version__, np.__version__))
    return hashlib.sha256(geometry.encode()).hexdigest()


def cache_dir() -> Path | None:
    """Where reduced workpieces are kept between runs: ``$CLAMPOPT_CACHE_DIR`` (``off``: not
    kept), else ``$XDG_CACHE_HOME/clampopt/reduced`` or ``~/.cache/clampopt/reduced``."""
    env = os.environ.get("CLAMPOPT_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "none") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "clampopt" / "reduced"


def _read_cached(key: str) -> ReducedWorkpiece | None:
    folder = cache_dir()
    path = folder / f"{key}.npz" if folder else None
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as arrays:
            return ReducedWorkpiece.from_arrays(arrays)
    except Exception:  # noqa: BLE001  unreadable, truncated or of another format: rebuilt and rewritten
        return None


def _write_cached(key: str, red: ReducedWorkpiece) -> None:
    folder = cache_dir()
    if folder is None:
        return
    tmp = None
    try:  # a temporary file renamed into place: a reader never sees half a file
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".npz.tmp", dir=folder)
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **red.to_arrays())
        os.replace(tmp, folder / f"{key}.npz")
    except OSError:  # a cache that cannot be written costs time, not the answer
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def reduced_workpiece(case: Case, pass_index: int, cut_points_m) -> ReducedWorkpiece:
    """The reduced FE workpiece at the start of pass ``pass_index`` enriched at
    ``cut_points_m``, in its compact form (:meth:`ReducedWorkpiece.compact`): cached in memory
    and on disk (:func:`cache_dir`) by the digest of the inputs it depends on, so a study's
    checks of a pass (its search, margins, the schedule's verifications) reduce it once."""
    pts = np.asarray(cut_points_m, float)
    key = _key(case, pass_index, pts)
    density = case.material.density_kg_per_m3
    red = _CACHE.get(key) or _read_cached(key)
    if red is None:
        work = flexible_workpiece(case, pass_index)
        red = reduce_workpiece(work, case.analysis.flexible.modes, pts).compact(pts)
        _write_cached(key, red)
    _CACHE[key] = red
    _CACHE.move_to_end(key)
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return red.with_density(density)


def excited_frequency_hz(setup: PassSetup) -> float:
    """The highest frequency of the cutting force's harmonics kept in the response."""
    return float(setup.spindle_omega_rad_per_s * np.max(setup.harmonic_index) / (2 * np.pi))


def check_retained_range(case: Case, red: ReducedWorkpiece, setup: PassSetup) -> None:
    """Raise :class:`ReductionRangeError` when the highest interior mode the reduction
    retains lies below the highest harmonic of the cutting force the response keeps: a
    workpiece mode in the excited range would be missing from the decision."""
    top = excited_frequency_hz(setup)
    if red.highest_retained_hz < top:
        raise ReductionRangeError(
            f"analysis.flexible.modes = {case.analysis.flexible.modes}: the reduced workpiece keeps its modes up to "
            f"{red.highest_retained_hz:.0f} Hz, below the {top:.0f} Hz of the highest cutting-force harmonic the "
            f"response keeps (analysis.harmonics = {case.analysis.harmonics} tooth harmonics): raise "
            "analysis.flexible.modes until the retained range covers it (docs/model.md 4.5)")


def mass_along_pass(red: ReducedWorkpiece, masses, rigid_q: np.ndarray) -> np.ndarray:
    """(n_pos, r, r): the reduced mass matrix at each position, ``M_r`` of the mesh at the pass
    start updated for the material removed since, ``M_p = M_r + M_r R A^-1 dM A^-1 R^T M_r``
    with ``R`` the rigid-body coordinates about the position's centre of mass, ``A = R^T M_r
    R`` the mesh's rigid-body mass matrix there and ``dM`` the rigid model's mass matrix at
    the position minus ``A``: then ``R^T M_p R`` is the rigid model's mass matrix exactly
    (docs/model.md 4.5). The update lies in the span of ``M_r R``: it leaves the mass of the
    deformation (everything mass-orthogonal to the rigid-body motions) that of the pass
    start, and changes the rigid-body inertia only."""
    out = np.empty((len(masses), red.size, red.size))
    for p, (m, r_q) in enumerate(zip(masses, rigid_q)):
        mr = red.mass @ r_q  # (r, 6)
        a = r_q.T @ mr
        dm = mass_matrix(m) - a
        b = np.linalg.solve(a, mr.T)  # A^-1 R^T M_r (6, r)
        upd = b.T @ dm @ b
        out[p] = red.mass + 0.5 * (upd + upd.T)
    return out


def check_cutting_points(case: Case, red: ReducedWorkpiece, setup: PassSetup) -> None:
    """Raise :class:`FlexibleInputError` when the point where a sampled position's cutting
    force acts (:func:`engaged_points`, on the cutter's periphery) lies off the pass's mesh by
    more than half the cutter's radius: the cutter would be cutting air (a tool path that does
    not match the workpiece, or a pass after the material is gone). Closer, the point goes to
    the nearest material (:func:`clampopt.fe.mesh.cutting_coupling`): the stripe generator
    books a level's last, narrower stripe with the engagement of a full one, which puts the
    point up to about a millimetre off the sliver actually cut (measured on the thin wall)."""
    tol = 0.25 * case.cutting.diameter_m
    for p, (x, eng) in enumerate(zip(red.cut_points_m, setup.engagement)):
        offset = red.cut_offsets_m[p]
        if offset > tol and not eng.in_air:
            raise FlexibleInputError(
                f"pass {setup.pass_index}, position {p}: the cutting force's point {np.round(x * 1e3, 3).tolist()} mm "
                f"lies {offset * 1e3:.2f} mm outside the remaining material (half the cutter's radius, "
                f"{tol * 1e3:g} mm, allowed): the tool path (tool_path) does not cut this workpiece (workpiece)")


def engaged_points(case: Case, setup: PassSetup) -> np.ndarray:
    """(n_pos, 3): where the cutting force acts on the flexible workpiece at each sampled
    position, the cutter's periphery at the centroid direction of the engaged arcs, at mid
    axial depth (docs/model.md 4.5). The tooth angle runs from ``+y_p`` towards ``+x_p``
    (Section 1.5), so an arc ``[a, b]`` has the direction ``(cos a - cos b) x_p + (sin b -
    sin a) y_p``. The rigid model applies the force on the tool axis (Section 4.4; for a rigid
    body only the moment arm differs, by the cutter's radius); on a flexible part the axis can
    lie in air (a stripe narrower than the radius) while the material cut is at the periphery.
    A position in air keeps the axis point (no force)."""
    from clampopt.model.response import position_frame

    radius = 0.5 * case.cutting.diameter_m
    out = np.array(setup.tool_position_m, float)
    for p, eng in enumerate(setup.engagement):
        if eng.in_air:
            continue
        a, b = eng.arcs_rad[:, 0], eng.arcs_rad[:, 1]
        local = np.array([np.sum(np.cos(a) - np.cos(b)), np.sum(np.sin(b) - np.sin(a)), 0.0])
        norm = np.linalg.norm(local)
        if norm > 1e-12:
            out[p] = out[p] + radius * (position_frame(case, setup, p).T @ (local / norm))
    return out


def flexible_pass_setup(case: Case, pass_index: int, spacing_m: float | None = None,
                        steps_per_tooth: int | None = None, harmonics: int | None = None) -> PassSetup:
    """The :class:`PassSetup` of the checks on the reduced FE workpiece (module docstring)."""
    case = rigid_laws_case(case)
    rigid = pass_setup(case, pass_index, spacing_m, steps_per_tooth, harmonics)
    points = engaged_points(case, rigid)
    red = reduced_workpiece(case, pass_index, points)
    check_retained_range(case, red, rigid)
    n_pos, r = rigid.n_positions, red.size
    fx = case.fixture
    check_cutting_points(case, red, rigid)
    cut_maps = np.stack([red.point_map(p) for p in points])  # (n_pos, 3, r)
    forces = rigid.position_force_n  # (n_pos, n_t, 3)
    gen = np.matmul(forces, cut_maps)  # (n_pos, n_t, r)
    spectrum = np.fft.rfft(gen, axis=1) / gen.shape[1]
    contact = red.contact_map(fx.frames).reshape(3 * fx.n_contacts, r).T  # (r, 3 n_c)
    c_mat, c_lin = red.static_compliance(fx.frames, case.gravity_m_per_s2)
    problems = tuple(dataclasses.replace(static_problem(fx, m, case.gravity_m_per_s2),
                                         workpiece_compliance_m_per_n=c_mat, workpiece_weight_displacement_m=c_lin)
                     for m in rigid.masses)
    rigid_q = np.stack([red.rigid_body_coordinates(m.center_of_mass_m) for m in rigid.masses])
    return dataclasses.replace(
        rigid, mass_matrix=mass_along_pass(red, rigid.masses, rigid_q),
        wrench=np.broadcast_to(contact, (n_pos, r, contact.shape[1])), problems=problems, generalized_force=gen,
        force_harmonics=spectrum[:, rigid.harmonic_index, :], stiffness_matrix=red.stiffness,
        rigid_coordinates=rigid_q, cut_maps=cut_maps, workpiece=red)
