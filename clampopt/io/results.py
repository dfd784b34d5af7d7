"""HDF5 result files: the layout every command shares, written atomically.

Root attributes: ``clampopt_version``, ``command``, ``config_yaml`` (full text),
``config_sha256``, ``created_utc``, ``pass_index``, ``schema_version``, and for results that
are reused by a study (``optimize``) the input digest: ``input_digest`` (SHA-256 over the
parts below), ``input_config_sha256`` (the validated configuration's content, comments and
layout left out), ``input_options`` (the command's options as JSON). :func:`input_digest`
computes it, :func:`read_inputs` reads it back. Groups
``/contacts`` and ``/workpiece`` are common; each command adds its own group. Every
dataset has a ``units`` attribute ("1" for dimensionless, "" for names and flags).
A file is written to a temporary file in the target folder and renamed into place, so an
interrupted run never leaves a half-written result; a run's result file and its plots are
renamed together (:func:`output_set`), under a lock on the folder, and the next run into a
folder removes the temporary files a killed run left there.
"""

from __future__ import annotations

import hashlib
import json
import os
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np

from clampopt import __version__
from clampopt.io.atomic import LOCK_NAME, OutputLockedError, atomic_path, output_set  # noqa: F401 (re-exported)
from clampopt.model.case import Case
from clampopt.model.geometry import MassProperties
from clampopt.model.statics import StaticSolution
from clampopt.registry import CRITERIA, OPTIMIZERS

SCHEMA_VERSION = "4"  # 2: input digest (input_digest, input_config_sha256, input_options); 3: continuation;
# 4: chatter decides (chatter_* datasets, chatter_limit, the regenerative arbiter)


def _sha256(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str).encode()).hexdigest()


def input_digest(case: Case, options: dict) -> dict:
    """What produced a result, as the root attributes ``input_*``: the configuration's
    content (its validated spec, so comments and formatting do not count), the command's
    options (JSON) and the result-schema version, with the digest over all three."""
    content = case.spec.model_dump(mode="json")
    if getattr(case.tool_path, "program_sha256", None):  # a G-code program's text is an input too
        content["gcode_program_sha256"] = case.tool_path.program_sha256
    if case.measured_sha256:  # and so are measured FRF files (spindle.<axis>.frf_file)
        content["measured_frf_sha256"] = dict(case.measured_sha256)  # axis -> file digest
    config_sha = _sha256(content)
    options_json = json.dumps(options, sort_keys=True, default=str)
    digest = _sha256({"config": config_sha, "options": options_json, "schema_version": SCHEMA_VERSION})
    return {"input_digest": digest, "input_config_sha256": config_sha, "input_options": options_json,
            "schema_version": SCHEMA_VERSION}


def read_inputs(path: str | Path) -> dict | None:
    """The ``input_*`` attributes and ``schema_version`` of a result file; ``None`` when the file
    cannot be read (missing, truncated, not HDF5). A file from before the digest has
    ``input_digest`` ``""``."""
    try:
        with h5py.File(path, "r") as f:
            a = f.attrs
            return {k: str(a.get(k, "")) for k in ("input_digest", "input_config_sha256", "input_options",
                                                   "schema_version")}
    except (OSError, KeyError):
        return None


#: Environment variable naming the results folder (default ``results``); ``make
#: RESULTS=...`` sets it for every command it runs.
RESULTS_DIR_ENV = "CLAMPOPT_RESULTS_DIR"


def results_root(results_dir: str | Path | None = None) -> Path:
    """``results_dir``, else ``$CLAMPOPT_RESULTS_DIR``, else ``results``."""
    return Path(results_dir if results_dir is not None else os.environ.get(RESULTS_DIR_ENV, "results"))


def study_dir(case: Case, results_dir: str | Path | None = None) -> Path:
    """``<results>/<config stem>``: the folder of a study's per-pass folders and its
    multi-pass files (``schedule.h5``, ``modal_sweep.h5``, overlay plots)."""
    return results_root(results_dir) / case.stem


def default_path(case: Case, pass_index: int, command: str, results_dir: str | Path | None = None) -> Path:
    """``<results>/<config stem>/pass-<k>/<command>.h5`` (``<results>``: see :func:`results_root`)."""
    return study_dir(case, results_dir) / f"pass-{pass_index:03d}" / f"{command}.h5"


def put(group: h5py.Group, name: str, data, units: str, description: str | None = None) -> h5py.Dataset:
    """Write one dataset with its ``units`` attribute (strings stored as UTF-8)."""
    if isinstance(data, str) or (isinstance(data, (list, tuple)) and data and isinstance(data[0], str)):
        ds = group.create_dataset(name, data=np.array(data, dtype=h5py.string_dtype()))
    else:
        ds = group.create_dataset(name, data=np.asarray(data))
    ds.attrs["units"] = units
    if description:
        ds.attrs["description"] = description
    return ds


@contextmanager
def result_file(path: str | Path, case: Case, command: str, pass_index: int, inputs: dict | None = None):
    """Open a new result file (atomically renamed on close) with the root attributes set
    (``inputs``: :func:`input_digest`, written as root attributes)."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["clampopt_version"] = __version__
            f.attrs["command"] = command
            f.attrs["config_yaml"] = case.text
            f.attrs["config_sha256"] = case.sha256
            f.attrs["config_source"] = str(case.source)
            f.attrs["created_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
            f.attrs["pass_index"] = int(pass_index)
            f.attrs["schema_version"] = SCHEMA_VERSION
            if not case.analysis.chatter_decides:  # said first: nothing here is certified against chatter
                from clampopt.checks.chatter.deciding import CHATTER_OFF_WARNING

                f.attrs["warning"] = CHATTER_OFF_WARNING
            for key, value in (inputs or {}).items():
                f.attrs[key] = value
            write_contacts(f, case)
            yield f


def write_contacts(f: h5py.File, case: Case) -> None:
    fx = case.fixture
    g = f.create_group("contacts")
    put(g, "names", list(fx.names), "", "contact names, config order, locators first")
    put(g, "kind", ["locator"] * fx.n_locators + ["clamp"] * fx.n_clamps, "")
    put(g, "position_m", fx.positions_m, "m", "contact points, workpiece frame")
    put(g, "normal", fx.normals, "1", "inward unit normals")
    put(g, "frame", fx.frames, "1", "local frames, rows x_i, y_i, z_i (z_i = normal)")
    put(g, "yield_force_n", fx.laws.yield_force_n, "N", "P_y of eq. (21)")
    put(g, "friction_coefficient", fx.laws.friction_coefficient, "1")


def write_workpiece(f: h5py.File, mass: MassProperties, reduced=None) -> None:
    """Mass properties; ``reduced``: the reduced FE workpiece of the decision, if any."""
    g = f.create_group("workpiece")
    if reduced is not None:  # docs/model.md 4.5
        r = g.create_group("reduced")
        put(r, "mesh_dof", reduced.mesh_dof, "", "DOF of the FE mesh at the pass start")
        put(r, "mesh_volume_error", reduced.mesh_volume_error, "1", "the mesh's volume over the in-process "
            "workpiece's, minus 1 (0 for stripes; a program's corners rounded to elements, docs/model.md 4.2)")
        put(r, "size", reduced.size, "", "reduced coordinates: 3 per contact + interior modes + cutting-point vectors")
        put(r, "retained_modes", reduced.retained_modes, "", "analysis.flexible.modes")
        put(r, "interior_frequencies_hz", reduced.interior_frequencies_hz, "Hz", "interior coordinates, ascending (fixed-interface Ritz values of the retained modes and the cutting-point enrichment together)")
        put(r, "highest_retained_hz", reduced.highest_retained_hz, "Hz", "highest retained mode")
    put(g, "mass_kg", mass.mass_kg, "kg")
    put(g, "center_of_mass_m", mass.center_of_mass_m, "m", "workpiece frame")
    put(g, "inertia_kg_m2", mass.inertia_kg_m2, "kg m^2", "about the current centre of mass, workpiece axes")
    put(g, "removed_volume_fraction", mass.removed_volume_fraction, "1")


def write_static(f: h5py.File, sol: StaticSolution, group: str = "static", zero_preload=None) -> None:
    g = f.create_group(group)
    if zero_preload is not None:
        put(g, "zero_preload", np.asarray(zero_preload, bool), "", "locator without preload under clamping alone")
    put(g, "clamp_forces_n", sol.clamp_forces_n, "N")
    put(g, "normal_force_n", sol.normal_force_n, "N", "P_i")
    put(g, "tangential_force_n", sol.tangential_force_n, "N", "Q_xi, Q_yi in the local frame")
    put(g, "normal_approach_m", sol.normal_approach_m, "m", "delta_zi, Hertz in series with element and workpiece")
    put(g, "tangential_deformation_m", sol.tangential_deformation_m, "m")
    put(g, "stiffness_n_per_m", sol.stiffness_n_per_m, "N/m", "series stiffness along x_i, y_i, z_i")
    put(g, "complementary_energy_j", sol.complementary_energy_j, "J")
    put(g, "yield_utilization", sol.yield_utilization, "1", "P / P_y")
    put(g, "friction_utilization", sol.friction_utilization, "1", "|Q| / (mu P)")
    put(g, "equilibrium_residual", sol.equilibrium_residual, "N, N m", "force (3) and moment about the centre of mass (3)")
    put(g, "duality_gap_j", sol.duality_gap_j, "J", "bound on the energy error of the interior-point solution")


def write_modal(f: h5py.File, res, spindle=()) -> h5py.Group:
    """``/modal``: modes of the fixture–workpiece system and the spindle–tool modes."""
    g = f.create_group("modal")
    g.attrs["model"] = res.model
    put(g, "model", res.model, "", "rigid (6 DOF at the centre of mass) or flexible (FE mesh)")
    put(g, "frequencies_hz", res.modes.frequencies_hz, "Hz")
    put(g, "damping_ratio", res.modes.damping_ratio, "1", "Rayleigh, zeta = alpha/(2w) + beta w/2")
    if res.model == "rigid":
        put(g, "mode_shapes", res.modes.shapes, "m/sqrt(kg), rad/sqrt(kg)",
            "mass-normalised, (u_x, u_y, u_z, theta_x, theta_y, theta_z) about the current centre of mass")
    else:
        put(g, "mode_shapes", res.modes.shapes, "m/sqrt(kg)", "mass-normalised nodal displacements, dof = 3 node + c")
    put(g, "contact_participation", res.modes.contact_participation, "1",
        "strain-energy share of each contact spring (x_i, y_i, z_i) per mode; sums to 1")
    put(g, "contact_stiffness_n_per_m", res.contact_stiffness_n_per_m, "N/m",
        "series contact springs used, along x_i, y_i, z_i")
    put(g, "workpiece_stiffness_used_n_per_m", res.workpiece_stiffness_n_per_m, "N/m",
        "k_w in series in the springs (inf: none; the flexible model's mesh carries it)")
    if "workpiece_local_stiffness_n_per_m" in res.extras:
        put(g, "workpiece_local_stiffness_n_per_m", res.extras["workpiece_local_stiffness_n_per_m"], "N/m",
            "k_w from the FE mesh: unit patch load, other contact patches held")
    if spindle:
        s = g.create_group("spindle")
        put(s, "axis", [a.axis for a in spindle], "")
        put(s, "natural_frequency_hz", [a.natural_frequency_hz for a in spindle], "Hz")
        put(s, "stiffness_n_per_m", [a.stiffness_n_per_m for a in spindle], "N/m")
        put(s, "damping_ratio", [a.damping_ratio for a in spindle], "1")
        put(s, "mass_kg", [a.mass_kg for a in spindle], "kg")
    return g


def write_modal_sweep(f: h5py.File, sweep, tooth_frequency_hz: float) -> None:
    g = f.require_group("modal").create_group("sweep")
    put(g, "pass_index", sweep.pass_index, "1")
    put(g, "frequencies_hz", sweep.frequencies_hz, "Hz", "rigid modes at the start of each pass")
    put(g, "mass_kg", sweep.mass_kg, "kg")
    put(g, "tooth_frequency_hz", tooth_frequency_hz, "Hz")


def write_mesh(f: h5py.File, mesh, modes) -> None:
    """``/mesh``: FE points and hexahedra (VTK order), and nodal mode shapes for ParaView."""
    g = f.create_group("mesh")
    put(g, "points_m", mesh.points_m, "m")
    put(g, "cells", mesh.cells.astype(np.int64), "1", "8-node hexahedra, VTK node order")
    nodal = modes.shapes.reshape(modes.shapes.shape[0], mesh.n_nodes, 3)
    put(g, "mode_shapes_nodal", nodal, "m/sqrt(kg)", "(K, n_nodes, 3), the same shapes as /modal/mode_shapes")


def write_xdmf(h5_path: str | Path, mesh, modes) -> Path:
    """XDMF sidecar (``<file>.xdmf``) so ParaView opens the mesh and every mode shape."""
    h5_name = Path(h5_path).name
    n_nodes, n_cells = mesh.n_nodes, mesh.cells.shape[0]
    k = modes.shapes.shape[0]
    attrs = []
    for m in range(k):
        attrs.append(f"""      <Attribute Name="mode {m + 1} ({modes.frequencies_hz[m]:.2f} Hz)" AttributeType="Vector" Center="Node">
        <DataItem ItemType="HyperSlab" Dimensions="{n_nodes} 3" Type="HyperSlab">
          <DataItem Dimensions="3 3" Format="XML">{m} 0 0 1 1 1 1 {n_nodes} 3</DataItem>
          <DataItem Dimensions="{k} {n_nodes} 3" NumberType="Float" Precision="8" Format="HDF">{h5_name}:/mesh/mode_shapes_nodal</DataItem>
        </DataItem>
      </Attribute>""")
    text = f"""<?xml version="1.0" ?>
<Xdmf Version="3.0">
  <Domain>
    <Grid Name="workpiece" GridType="Uniform">
      <Topology TopologyType="Hexahedron" NumberOfElements="{n_cells}">
        <DataItem Dimensions="{n_cells} 8" NumberType="Int" Precision="8" Format="HDF">{h5_name}:/mesh/cells</DataItem>
      </Topology>
      <Geometry GeometryType="XYZ">
        <DataItem Dimensions="{n_nodes} 3" NumberType="Float" Precision="8" Format="HDF">{h5_name}:/mesh/points_m</DataItem>
      </Geometry>
{chr(10).join(attrs)}
    </Grid>
  </Domain>
</Xdmf>
"""
    out = Path(h5_path).with_suffix(".xdmf")
    with atomic_path(out) as tmp:
        tmp.write_text(text)
    return out


def write_simulate(f: h5py.File, setup, dyn, resp, tooth_frequency_hz: float, clamp_forces_n) -> h5py.Group:
    """``/simulate``: steady response over one revolution at each sampled tool position."""
    g = f.create_group("simulate")
    n_pos = setup.n_positions
    put(g, "clamp_forces_n", clamp_forces_n, "N")
    put(g, "tool_position_m", setup.tool_position_m, "m", "cutting point (tool axis, mid axial depth)")
    put(g, "front_m", setup.fronts_m, "m", "position along the pass (stripes: cut-front coordinate along the "
        "feed axis; a program: path length from the pass start)")
    put(g, "time_s", setup.time_s, "s", "one spindle revolution")
    put(g, "tooth_frequency_hz", tooth_frequency_hz, "Hz")
    put(g, "harmonic_index", setup.harmonic_index, "1", "spindle-frequency multiples in the steady response")
    forces = setup.position_force_n if setup.position_force_n is not None else \
        np.broadcast_to(setup.force_n, (n_pos,) + setup.force_n.shape)
    put(g, "cutting_force_n", forces, "N", "kinematic force on the workpiece, workpiece frame")
    if hasattr(resp, "modal_displacement"):  # flexible workpiece through its lowest modes
        g.attrs["workpiece_model"] = "flexible"
        put(g, "workpiece_model", "flexible", "")
        put(g, "modal_displacement", resp.modal_displacement, "m sqrt(kg)", "mass-normalised modal coordinates")
        put(g, "cut_point_displacement_m", resp.cut_displacement_m, "m", "workpiece at the cutting point")
    else:
        g.attrs["workpiece_model"] = "rigid"
        put(g, "workpiece_model", "rigid", "")
        put(g, "workpiece_displacement", resp.displacement, "m, rad",
            "(u_x, u_y, u_z, theta_x, theta_y, theta_z) about the current centre of mass")
        put(g, "workpiece_acceleration", resp.acceleration, "m/s^2, rad/s^2")
    put(g, "contact_displacement_m", resp.contact_displacement_m, "m",
        "dynamic d_i in the local frames (index 2 normal; > 0 towards lift-off)")
    put(g, "contact_force_n", resp.contact_force_n, "N", "static + dynamic (Q_x, Q_y, P), local frames")
    put(g, "static_normal_force_n", dyn.static.normal_force_n, "N", "static preload at each sampled position")
    put(g, "static_tangential_force_n", dyn.static.tangential_force_n, "N")
    put(g, "contact_stiffness_n_per_m", np.broadcast_to(dyn.contact_stiffness_n_per_m,
                                                        (n_pos,) + np.shape(dyn.contact_stiffness_n_per_m)[-2:]), "N/m")
    put(g, "mass_kg", [m.mass_kg for m in setup.masses], "kg")
    put(g, "center_of_mass_m", np.array([m.center_of_mass_m for m in setup.masses]), "m")
    return g


def write_time_domain(f: h5py.File, td) -> None:
    g = f.require_group("simulate").create_group("time_domain")
    put(g, "time_s", td.time_s, "s")
    put(g, "steps_per_tooth", td.steps_per_tooth, "1")
    put(g, "front_m", td.front_m, "m")
    put(g, "position_index", td.position_index, "1", "sampled position whose dynamics is in force")
    put(g, "cutting_force_n", td.cutting_force_n, "N", "on the workpiece, workpiece frame, regenerative chip")
    put(g, "workpiece_displacement", td.displacement, "m, rad")
    put(g, "tool_displacement_m", td.tool_displacement_m, "m", "spindle-tool, workpiece axes")
    put(g, "contact_displacement_m", td.contact_displacement_m, "m", "local frames")


def write_stability(f: h5py.File, margins, setup, group: str = "stability") -> h5py.Group:
    """``/stability``: the checks of docs/model.md Section 7 per contact over the pass."""
    g = f.create_group(group)
    put(g, "criterion", margins.criterion, "", CRITERIA.describe()[margins.criterion])
    g.attrs["criterion_description"] = CRITERIA.describe()[margins.criterion]
    put(g, "stable", bool(margins.stable), "", "verdict of the configured criterion")
    put(g, "limiting_contact", margins.limiting_contact, "", "contact (or 'restraint') closest to failing")
    put(g, "limiting_check", margins.limiting_check, "")
    put(g, "utilization", margins.utilization, "1", "largest deciding utilisation (> 1 fails)")
    put(g, "violation", margins.violation, "1", "sum of deciding utilisations above 1")
    put(g, "clamp_forces_n", margins.clamp_forces_n, "N")
    put(g, "liftoff_m", margins.liftoff_m, "m", "max over the pass of Delta_z = d_z - delta_z; <= 0 holds")
    put(g, "liftoff_ratio", margins.liftoff_ratio, "1", "max d_z / delta_z; below 1 holds")
    put(g, "slip_n", margins.slip_n, "N", "max of |Q(t)| - mu P(t) (nonlinear normal law); <= 0 holds")
    put(g, "slip_ratio", margins.slip_ratio, "1", "max |Q(t)| / (mu P(t)); below 1 holds")
    put(g, "min_normal_force_n", margins.min_normal_force_n, "N", "min over the pass of P(t)")
    put(g, "worst_tool_position_m", setup.tool_position_m[margins.worst_position_index], "m",
        "tool position of each contact's worst deciding local check")
    put(g, "restraint_load_factor", margins.restraint_load_factor, "1",
        "largest factor on the machining load (cutting + inertia) that the fixture can still balance; >= 1 holds")
    put(g, "restraint_worst_tool_position_m", setup.tool_position_m[margins.restraint_position_index], "m")
    put(g, "restraint_along_pass", margins.restraint_along_pass, "1", "load factor at each sampled position")
    put(g, "tool_position_m", setup.tool_position_m, "m")
    put(g, "front_m", setup.fronts_m, "m", "cut-front coordinate along the feed axis at each sampled position")
    if margins.liftoff_ratio_along_pass is not None:
        put(g, "liftoff_ratio_along_pass", margins.liftoff_ratio_along_pass, "1",
            "(n_pos, n_c) max d_z / delta_z at each sampled position")
    if margins.slip_ratio_along_pass is not None:
        put(g, "slip_ratio_along_pass", margins.slip_ratio_along_pass, "1",
            "(n_pos, n_c) max |Q| / (mu P) at each sampled position")
    put(g, "static_lifted", margins.static_lifted, "", "contact without preload under clamping alone")
    put(g, "yield_utilization", margins.yield_utilization, "1", "P / P_y of the static preload (max over the pass)")
    return g


def write_optimize(f: h5py.File, res, settings) -> h5py.Group:
    """``/optimize``: the optimum, its search history and settings."""
    g = f.create_group("optimize")
    put(g, "clamp_forces_n", res.clamp_forces_n, "N", "optimum (or least-violating candidate when not stable)")
    put(g, "norm_n", res.norm_n, "N", "objective ||F_c||_2")
    put(g, "stable", bool(res.stable), "")
    put(g, "method", res.method, "", OPTIMIZERS.describe()[res.method])
    put(g, "criterion", res.criterion, "", CRITERIA.describe()[res.criterion])
    put(g, "evaluations", res.evaluations, "1", "stability evaluations used")
    put(g, "upper_bound_n", res.upper_bound_n, "N", "upper bound in force at the end (grown when nothing was stable)")
    put(g, "wall_time_s", res.wall_time_s, "s")
    put(g, "seed", res.seed, "1", "PSO seed (-1 for the deterministic grid)")
    put(g, "message", res.message, "")
    h = g.create_group("history")
    put(h, "gbest_norm_n", res.history_gbest_norm_n, "N", "global best after each iteration (grid: each refinement)")
    put(h, "gbest_clamp_forces_n", res.history_gbest_clamp_forces_n, "N")
    put(h, "gbest_stable", res.history_gbest_stable, "")
    s = g.create_group("settings")
    for key, value in settings.model_dump(exclude={"method"}).items():  # the method is /optimize/method
        put(s, key, value, "N" if key.endswith("_n") else "1")
    return g


def write_linear(g: h5py.Group, res) -> h5py.Group:
    """``/optimize/linear``: the fast-criterion optimum, kept beside an answer that is not it
    (certified criterion, ``--refine nonlinear``)."""
    h = g.create_group("linear")
    put(h, "clamp_forces_n", res.clamp_forces_n, "N", "fast-criterion optimum (not the answer)")
    put(h, "norm_n", res.norm_n, "N")
    put(h, "stable", bool(res.stable), "", "under its own (fast) criterion")
    put(h, "criterion", res.criterion, "")
    put(h, "method", res.method, "")
    put(h, "evaluations", res.evaluations, "1")
    put(h, "wall_time_s", res.wall_time_s, "s")
    return h


def write_certified(g: h5py.Group, cert, check, setup) -> h5py.Group:
    """``/optimize/nonlinear``: the certificate (the nonlinear check at every sampled position
    of the answer) and the search that found it."""
    h = write_nonlinear(g, check, setup, "nonlinear")
    put(h, "below_scale", cert.below_scale, "1", "factor on the answer checked for minimality")
    put(h, "below_fails_at", cert.below_fails_at, "1",
        "sampled position where below_scale x the answer fails (-1: not checked)")
    if cert.failing_below_n is not None:
        put(h, "failing_below_n", cert.failing_below_n, "N", "nearest failing force found on the answer's ray")
    put(h, "search_directions", cert.directions, "1", "(n_dir, n_clamps) unit directions searched")
    put(h, "search_holding_norm_n", cert.holding_norm_n, "N", "holding norm found along each (inf: none better)")
    put(h, "active_positions", cert.active_positions, "1", "positions that failed during the search")
    put(h, "simulations", cert.simulations, "1", "nonlinear integrations (one position each)")
    put(h, "search_wall_time_s", cert.wall_time_s, "s")
    return h


def read_pass_summary(path) -> dict:

    """The schedule's row of one pass from its optimize.h5 (deterministic content only)."""
    with h5py.File(path, "r") as f:
        o, s = f["optimize"], f["stability"]
        return {
            "pass_index": int(f.attrs["pass_index"]),
            "clamp_forces_n": o["clamp_forces_n"][()],
            "norm_n": float(o["norm_n"][()]),
            "stable": bool(o["stable"][()]),
            "method": o["method"][()].decode(),
            "criterion": o["criterion"][()].decode(),
            "evaluations": int(o["evaluations"][()]),
            "limiting_contact": s["limiting_contact"][()].decode(),
            "limiting_check": s["limiting_check"][()].decode(),
            "chatter_spectral_radius": float(s["chatter_spectral_radius"][()]) if "chatter_spectral_radius" in s
            else float("nan"),
            "chatter_depth_ratio": float(o["chatter_limit/depth_ratio"][()]) if "chatter_limit/depth_ratio" in o
            else float("nan"),
            **{key: o[key][()] for key in ("clamp_lower_bound_n", "clamp_upper_bound_n") if key in o},
            **{key: float(o[f"margins/{key}"][()]) if f"margins/{key}" in o else float("nan")
               for key in ("cutting_force_factor", "clamp_drop_factor")},
            "robust": bool(o["robust/verified"][()]) if "robust/verified" in o else None,
        }


def read_active_positions(path):
    """``/optimize/nonlinear/active_positions`` of a certified pass result (``None``: none)."""
    with h5py.File(path, "r") as f:
        key = "optimize/nonlinear/active_positions"
        return np.asarray(f[key][()], int) if key in f else None


def write_nonlinear(parent: h5py.Group, res, setup, name: str = "nonlinear") -> h5py.Group:
    """Nonlinear contact check (docs/model.md Section 7, check 4) at sampled positions."""
    g = parent.create_group(name)
    put(g, "stable", bool(res.stable), "", "no separation after the transient and drift below tolerance everywhere")
    put(g, "position_index", res.positions, "1", "sampled positions simulated")
    put(g, "tool_position_m", setup.tool_position_m[res.positions], "m")
    put(g, "stable_at", res.stable_at, "")
    put(g, "min_normal_force_n", res.min_normal_force_n, "N", "(n_pos, n_c) after the entry transient")
    put(g, "slip_per_rev_m", res.slip_per_rev_m, "m", "(n_pos, n_c) slip path per revolution after the transient")
    put(g, "separation_events", res.separation_events, "1", "(n_pos, n_c) contact losses after the transient")
    put(g, "drift_per_rev_m", res.drift_per_rev_m, "m", "(n_pos, 3) drift of the mean position per revolution")
    put(g, "contact_drift_per_rev_m", res.contact_drift_per_rev_m, "m", "(n_pos, n_c)")
    first = res.results[0]
    put(g, "dt_s", first.dt_s, "s")
    put(g, "revolutions", first.revolutions, "1")
    if first.retained_modes:  # the flexible workpiece by mode acceleration (docs/model.md 7.5)
        put(g, "retained_modes", np.array([r.retained_modes for r in res.results]), "1",
            "(n_pos,) modes integrated, of reduced_size; those above cutoff_hz quasi-static")
        put(g, "reduced_size", first.reduced_size, "1")
        put(g, "cutoff_hz", first.cutoff_hz, "Hz")
    g.attrs["clamp_model"] = first.clamp_model
    g.attrs["tangential_model"] = first.tangential_model
    g.attrs["damping_model"] = first.damping_model
    return g


def write_refine(parent: h5py.Group, ref, setup) -> None:
    g = parent.create_group("refine")
    put(g, "method", "nonlinear", "")
    put(g, "scale", ref.scale, "1", "factor on the optimum at which the nonlinear check holds everywhere")
    put(g, "clamp_forces_n", ref.clamp_forces_n, "N", "the refined clamp forces: the answer to cut with")
    put(g, "stable", bool(ref.stable), "")
    put(g, "simulations", ref.simulations, "1", "nonlinear pass checks run by the bisection")
    write_nonlinear(g, ref.check, setup, "check")


def write_chatter(parent: h5py.Group, ch, setup) -> None:
    g = parent.create_group("chatter")
    put(g, "spectral_radius", ch.max_spectral_radius, "1", "max over the checked positions (< 1: chatter-free)")
    put(g, "stable", bool(ch.stable), "")
    put(g, "position_index", ch.position_index, "1")
    put(g, "tool_position_m", setup.tool_position_m[ch.position_index], "m")
    put(g, "spectral_radius_at", ch.spectral_radius, "1")
    if getattr(ch, "axial_depth_m", None) is not None:
        put(g, "axial_depth_m", ch.axial_depth_m, "m", "axial depth of cut at each checked position (a G-code "
            "program's engagement; 0: in air)")
    put(g, "kind", list(ch.kind), "", "critical multiplier: hopf (complex), flip (real < 0), fold (real > 0)")
    put(g, "intervals_per_period", ch.intervals_per_period, "1")
    put(g, "method", ch.method, "", "discretisation (clampopt.registry.CHATTER_METHODS)")


def write_lobes(parent: h5py.Group, lobes, method: str, intervals_per_period: int) -> None:
    """``lobes``: :class:`clampopt.runs.simulate.Lobes`."""
    g = parent.create_group("lobes")
    put(g, "spindle_speed_rpm", lobes.speeds_rpm, "rpm")
    put(g, "method", method, "", "discretisation (clampopt.registry.CHATTER_METHODS)")
    put(g, "intervals_per_period", intervals_per_period, "1")
    put(g, "resolved_min_rpm", lobes.resolved_min_rpm, "rpm",
        "below it the intervals give fewer than 6 a period of the fastest mode: raise analysis.chatter_intervals")
    for label, (depth, kind) in lobes.curves.items():
        suffix = "" if label == "pass" else f"_{label}"
        put(g, f"critical_depth_m{suffix}", depth, "m", f"critical axial depth ({label}); inf: stable to 50 mm")
        put(g, f"kind{suffix}", list(kind), "", "hopf or flip (period doubling) boundary")


def write_harmonics_coverage(g: h5py.Group, cover) -> h5py.Group:
    """``harmonics``: the peak dynamic contact force of the fast checks' kept harmonics against
    every harmonic of the force's time grid (clampopt.checks.harmonics, docs/model.md 6.1)."""
    h = g.create_group("harmonics")
    h.attrs["description"] = ("the linear steady response with the kept tooth harmonics against every one below "
                              "the time grid's Nyquist frequency, at the checked clamp forces")
    put(h, "kept", cover.kept, "1", "tooth harmonics kept (analysis.harmonics)")
    put(h, "available", cover.available, "1", "tooth harmonics the time grid holds (analysis.steps_per_tooth / 2)")
    put(h, "kept_top_hz", cover.kept_top_hz, "Hz")
    put(h, "available_top_hz", cover.available_top_hz, "Hz")
    put(h, "peak_dynamic_contact_force_kept_n", cover.peak_kept_n, "N")
    put(h, "peak_dynamic_contact_force_all_n", cover.peak_all_n, "N", f"at {cover.contact}, position {cover.position}")
    put(h, "missed", cover.missed, "1", "the peak with every harmonic over the kept ones', minus 1")
    return h
