"""Out-of-sample validation of the robust certificate (issue 23, docs/robustness.md):
for the first and last pass of ``configs/pocket.yaml`` (with the shop-floor set of
``configs/uncertainty/shop-floor.yaml``) and ``configs/pocket-pads-robust.yaml``, the robust
and the deterministic answer under the configured (certified) criterion, then ``--draws``
random draws from the whole set (seeded; not the scenarios the search used), each checked at
the delivered forces ``F (1 - accuracy)`` by the deciding check (the full nonlinear contact
check with chatter at every sampled position).

    .venv/bin/python benchmarks/robust_validation.py [--draws 200] [--seed 2026]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import clampopt  # noqa: F401  (sets the BLAS threads before numpy)
import numpy as np

from clampopt.io.config import load_config
from clampopt.model.uncertainty import perturbed
from clampopt.runs.optimize import optimize_options, run_optimize
from clampopt.runs.robust import deciding_check

ROOT = Path(__file__).resolve().parents[1]
SET = ROOT / "configs" / "uncertainty" / "shop-floor.yaml"
CASES = (("pocket.yaml + shop-floor", ROOT / "configs" / "pocket.yaml", SET),
         ("pocket-pads-robust.yaml", ROOT / "configs" / "pocket-pads-robust.yaml", None))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--passes", default="first,last")
    a = ap.parse_args()
    for label, cfg, unc in CASES:
        case = load_config(cfg, unc)
        det_case = dataclasses.replace(case, uncertainty=None)
        for which in a.passes.split(","):
            k = case.resolve_pass(which)
            o = optimize_options(case)
            t = time.perf_counter()
            det = run_optimize(det_case, k, o)
            t_det = time.perf_counter() - t
            t = time.perf_counter()
            rob = run_optimize(case, k, o)
            t_rob = time.perf_counter() - t
            u = case.uncertainty
            check = deciding_check(dataclasses.replace(case, uncertainty=None), k, o.criterion, True)
            rng = np.random.default_rng(a.seed)
            fail_rob = fail_det = 0
            for _ in range(a.draws):
                sc = u.draw(rng)
                fail_rob += not check(sc, u.applied_forces_n(rob.result.clamp_forces_n))
                fail_det += not check(sc, u.applied_forces_n(det.result.clamp_forces_n))
            print(f"{label} pass {k}: deterministic {det.result.clamp_forces_n.round().tolist()} "
                  f"|F| {det.result.norm_n:.0f} N ({t_det:.1f} s); robust {rob.result.clamp_forces_n.round().tolist()} "
                  f"|F| {rob.result.norm_n:.0f} N ({t_rob:.1f} s, {rob.robust.rounds} rounds, verified "
                  f"{rob.robust.verified}, stable {rob.result.stable}); price {rob.result.norm_n / det.result.norm_n:.3f}; "
                  f"{a.draws} draws (seed {a.seed}): robust fails {fail_rob}, deterministic fails {fail_det}",
                  flush=True)


if __name__ == "__main__":
    main()
