"""HDF5 result files: the layout every command shares, written atomically.

Root attributes: ``clampopt_version``, ``command``, ``config_yaml`` (full text),
``config_sha256``, ``created_utc``, ``pass_index``, ``schema_version``. Groups
``/contacts`` and ``/workpiece`` are common; each command adds its own group. Every
dataset has a ``units`` attribute ("1" for dimensionless, "" for names and flags).
A file is written to a temporary file in the target folder and renamed into place, so an
interrupted run never leaves a half-written result.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .config import Study
from .geometry import MassProperties
from .statics import StaticSolution

SCHEMA_VERSION = "1"


def default_path(study: Study, pass_index: int, command: str, results_dir: str | Path = "results") -> Path:
    """``results/<config stem>/pass-<k>/<command>.h5``."""
    return Path(results_dir) / study.stem / f"pass-{pass_index:03d}" / f"{command}.h5"


@contextmanager
def atomic_path(path: str | Path, suffix: str | None = None):
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix or target.suffix + ".tmp", dir=target.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
def result_file(path: str | Path, study: Study, command: str, pass_index: int):
    """Open a new result file (atomically renamed on close) with the root attributes set."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["clampopt_version"] = __version__
            f.attrs["command"] = command
            f.attrs["config_yaml"] = study.text
            f.attrs["config_sha256"] = study.sha256
            f.attrs["config_source"] = str(study.source)
            f.attrs["created_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
            f.attrs["pass_index"] = int(pass_index)
            f.attrs["schema_version"] = SCHEMA_VERSION
            write_contacts(f, study)
            yield f


def write_contacts(f: h5py.File, study: Study) -> None:
    fx = study.fixture
    g = f.create_group("contacts")
    put(g, "names", list(fx.names), "", "contact names, config order, locators first")
    put(g, "kind", ["locator"] * fx.n_locators + ["clamp"] * fx.n_clamps, "")
    put(g, "position_m", fx.positions_m, "m", "contact points, workpiece frame")
    put(g, "normal", fx.normals, "1", "inward unit normals")
    put(g, "frame", fx.frames, "1", "local frames, rows x_i, y_i, z_i (z_i = normal)")
    put(g, "yield_force_n", fx.laws.yield_force_n, "N", "P_y of eq. (21)")
    put(g, "friction_coefficient", fx.laws.friction_coefficient, "1")


def write_workpiece(f: h5py.File, mass: MassProperties) -> None:
    g = f.create_group("workpiece")
    put(g, "mass_kg", mass.mass_kg, "kg")
    put(g, "center_of_mass_m", mass.center_of_mass_m, "m", "workpiece frame")
    put(g, "inertia_kg_m2", mass.inertia_kg_m2, "kg m^2", "about the current centre of mass, workpiece axes")
    put(g, "removed_volume_fraction", mass.removed_volume_fraction, "1")


def write_static(f: h5py.File, sol: StaticSolution, group: str = "static") -> None:
    g = f.create_group(group)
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
