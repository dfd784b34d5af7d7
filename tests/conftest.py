"""Shared fixtures: the pocket example, a helper to write modified configs, and the guard
that keeps every test out of the checkout (results go to ``tmp_path``)."""

from __future__ import annotations

import copy
import os
import tempfile
from pathlib import Path

import pytest
import yaml

from clampopt.io.config import load_config, parse_config
from clampopt.io.results import RESULTS_DIR_ENV

# the reduced FE workpieces the flexible decision caches on disk (clampopt.fe.decision): a
# folder of the session's own (one per xdist worker), not the user's ~/.cache
os.environ["CLAMPOPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="clampopt-test-cache-")

ROOT = Path(__file__).resolve().parents[1]
POCKET = ROOT / "configs" / "pocket.yaml"

# caches the interpreter, numba and pytest keep next to the sources; not test output
_IGNORED_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis"}


def _checkout_files() -> set[Path]:
    files = set()
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in _IGNORED_DIRS and not d.endswith(".egg-info")]
        files.update(Path(dirpath, f).relative_to(ROOT) for f in filenames)
    return files


@pytest.fixture(scope="session", autouse=True)
def checkout_untouched():
    """Fails the session if any test created or deleted a file in the checkout."""
    before = _checkout_files()
    yield
    after = _checkout_files()
    assert after == before, (f"tests wrote into the checkout: created {sorted(map(str, after - before))}, "
                             f"deleted {sorted(map(str, before - after))}")


#: variables that change what a later test's subprocess does (kernel cache, result folder, progress)
WATCHED_ENV = ("NUMBA_", "CLAMPOPT_", "OMP_", "OPENBLAS_", "MKL_")


@pytest.fixture(autouse=True)
def environment_restored():
    """No test leaves a watched environment variable changed behind it: later tests' subprocesses
    inherit it (a leaked NUMBA_CACHE_DIR made every later CLI process compile its kernels anew)."""
    def watched():
        return {k: v for k, v in os.environ.items() if k.startswith(WATCHED_ENV)}

    before = watched()
    yield
    after = watched()
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert not changed, f"the test left environment variables changed: {changed}"


@pytest.fixture(autouse=True)
def results_in_tmp(tmp_path, monkeypatch):
    """Every test runs in its own temporary folder, and the CLI's default result paths
    (``$CLAMPOPT_RESULTS_DIR``) point there: nothing lands in the checkout's results/."""
    monkeypatch.setenv(RESULTS_DIR_ENV, str(tmp_path / "results"))
    monkeypatch.chdir(tmp_path)


@pytest.fixture(scope="session")
def pocket():
    return load_config(POCKET)


@pytest.fixture(scope="session")
def pocket_dict():
    return yaml.safe_load(POCKET.read_text())


@pytest.fixture(scope="session")
def certified_first_pass(pocket):
    """``(setup, CertifiedResult)`` of the example's first pass, certified from the fast
    optimum [2008, 9595] N in the 1-64 kN box: built once for every test that checks it."""
    from clampopt.model.response import pass_setup
    from clampopt.study.certify import certify

    setup = pass_setup(pocket, 1)
    return setup, certify(pocket, setup, 1000.0, 64000.0, start_n=[2008.0, 9595.0])


#: the pocket on the flexible workpiece, coarse (50 mm elements, three positions a pass): the
#: flexible decision's and arbiter's tests
COARSE_FLEXIBLE = {"workpiece": {"model": "flexible"}, "analysis": {"flexible": {"element_size_mm": 50.0},
                                                                    "sample_spacing_mm": 100.0}}


@pytest.fixture(scope="session")
def flex(pocket):
    from clampopt.io.config import modified

    return modified(pocket, COARSE_FLEXIBLE)


@pytest.fixture(scope="session")
def flex_setup(flex):
    """The coarse flexible pocket's first pass, reduced (clampopt.fe.decision)."""
    from clampopt.fe.decision import flexible_pass_setup

    return flexible_pass_setup(flex, 1)


def variant(base: dict, edit) -> dict:
    """A deep copy of a config dict changed by ``edit(d)``."""
    d = copy.deepcopy(base)
    edit(d)
    return d


def case_from(d: dict):
    return parse_config(yaml.safe_dump(d), "<test>")


def write_config(tmp_path: Path, d: dict, name: str = "case.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.fixture(scope="session")
def shoulder(tmp_path_factory):
    """The example with a pocket open on three sides (x = +-150, y = 150) as (stripes case,
    the same cut as the stripe generator's program, folder): the generator's idealisation
    (every stripe at the configured radial depth, no walls) is exact there, so the exported
    program must reproduce it. On the closed pocket of configs/pocket.yaml the generator's
    cutter overlaps the walls (docs/gcode.md)."""
    from clampopt.toolpath.stripes import stripe_program

    d = yaml.safe_load(POCKET.read_text())
    d["tool_path"]["pocket"] = {"lower_mm": [-150, -50, 0], "upper_mm": [150, 150, 150]}
    root = tmp_path_factory.mktemp("shoulder")
    (root / "stripes.yaml").write_text(yaml.safe_dump(d))
    stripes = load_config(root / "stripes.yaml")
    program = stripe_program(stripes)
    d.pop("tool_path")
    for key in ("feed_rate_mm_per_s", "axial_depth_mm", "radial_depth_mm", "milling"):
        d["cutting"].pop(key)
    d["gcode"] = {"program": "stripes.nc", "program_zero_mm": [0, 0, 0],
                  "safe_box_mm": {"lower_mm": [-200, -200, -150], "upper_mm": [200, 200, 200]}}
    (root / "stripes.nc").write_text(program)
    (root / "gcode.yaml").write_text(yaml.safe_dump(d))
    return stripes, load_config(root / "gcode.yaml"), root
