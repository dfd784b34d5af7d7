"""Convergence of the flexible workpiece for the decision (docs/model.md 4.5): the reduced
model against the full FE model it reduces, and the full FE model against mesh refinement.

    .venv/bin/python benchmarks/flexible_convergence.py [CONFIG] [--pass K] [--sizes 50,25,12.5]

Prints markdown tables: (a) at the configuration's element size, for 6 / 12 / 24 retained
modes, the worst relative error of the lowest 10 frequencies on the contact springs at the
configuration's nominal clamp forces (the flexible statics' preloads), the worst relative
error of the contacts' compliance (local frames, 3 n_c x 3 n_c, on the same springs), the
size and the time of the reduction; (b) the full model's lowest 10 frequencies at each mesh
size. Asserts nothing (tests/test_reduction.py asserts the properties).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import clampopt  # noqa: E402,F401  first: one BLAS thread
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
import scipy.sparse as sp  # noqa: E402

from clampopt.fe import mesh as fe  # noqa: E402
from clampopt.fe.decision import flexible_pass_setup, rigid_laws_case  # noqa: E402
from clampopt.fe.reduction import reduce_workpiece  # noqa: E402
from clampopt.fe.workpiece import contact_spring_matrix, flexible_modes, flexible_workpiece  # noqa: E402
from clampopt.io.config import load_config, modified  # noqa: E402
from clampopt.model.response import static_along_pass  # noqa: E402

N_FREQ = 10


def springs_at_clamping(case, k: int) -> np.ndarray:
    """(n_c, 3) contact springs at the nominal clamp forces, flexible statics at the pass start."""
    setup = flexible_pass_setup(modified(case, {"workpiece": {"model": "flexible"}}), k)
    return static_along_pass(setup, case.fixture.nominal_clamp_forces_n).stiffness_n_per_m[0]


def contact_compliance_full(work, frames, k_c) -> np.ndarray:
    t = sp.vstack([sp.csr_matrix(r) @ c for r, c in zip(frames, work.couplings)]).tocsr()
    solve = fe._spd_solver((work.stiffness + contact_spring_matrix(work, frames, k_c)).tocsc(), work.mesh.points_m)
    return t @ solve(t.T.toarray())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config", nargs="?", default=str(ROOT / "configs" / "pocket.yaml"))
    ap.add_argument("--pass", dest="k", type=int, default=1)
    ap.add_argument("--sizes", default="50,25,12.5", help="element sizes in mm for the refinement table")
    args = ap.parse_args()
    case = rigid_laws_case(load_config(args.config))
    k, frames = args.k, case.fixture.frames
    k_c = springs_at_clamping(case, k)
    h = case.analysis.flexible.element_size_m
    work = flexible_workpiece(case, k)
    t0 = time.perf_counter()
    full = flexible_modes(work, frames, k_c, case.damping, N_FREQ + 6)
    t_full = time.perf_counter() - t0
    f_full = full.frequencies_hz[:N_FREQ]
    g_full = contact_compliance_full(work, frames, k_c)
    print(f"{args.config}, pass {k}, {h * 1e3:g} mm elements, {work.n_dof} DOF, springs at "
          f"{case.fixture.nominal_clamp_forces_n.tolist()} N; full FE modes {t_full:.1f} s\n")
    print("| retained modes | reduced size | reduction time | worst error, lowest 10 frequencies | "
          "worst error, contact compliance |")
    print("|---|---|---|---|---|")
    cut = flexible_pass_setup(modified(case, {"workpiece": {"model": "flexible"}}), k).tool_position_m
    for n in (6, 12, 24):
        t0 = time.perf_counter()
        red = reduce_workpiece(work, n, cut)
        t_red = time.perf_counter() - t0
        kr = red.system_stiffness(frames, k_c)
        f_red = np.sqrt(np.maximum(scipy.linalg.eigh(kr, red.mass, eigvals_only=True), 0)) / (2 * np.pi)
        err_f = np.max(np.abs(f_red[:N_FREQ] / f_full - 1))
        rc = red.contact_map(frames).reshape(-1, red.size)
        g_red = rc @ np.linalg.solve(kr, rc.T)
        err_g = np.max(np.abs(g_red - g_full)) / np.max(np.abs(g_full))
        print(f"| {n} | {red.size} | {t_red:.1f} s | {100 * err_f:.3g} % | {err_g:.1e} (of the largest entry) |")
    print("\n| element size | DOF | lowest 10 frequencies, Hz |")
    print("|---|---|---|")
    for size_mm in (float(s) for s in args.sizes.split(",")):
        w = flexible_workpiece(case, k, element_size_m=size_mm * 1e-3)
        f = flexible_modes(w, frames, k_c, case.damping, N_FREQ).frequencies_hz
        print(f"| {size_mm:g} mm | {w.n_dof} | {', '.join(f'{x:.1f}' for x in f)} |")


if __name__ == "__main__":
    main()
