"""``clampopt report``: one self-contained HTML file written from the HDF5 files alone, opened
in a real headless browser (Chromium): it renders with every image decoded and no console
message, and the numbers it shows are the ones in the result files. The screenshot is kept as
a test artefact (``report.png`` in the test's tmp folder; also copied to
``$CLAMPOPT_TEST_ARTEFACTS`` when set)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import h5py
import numpy as np
import pytest

from clampopt.api import optimize_options, run_modal, run_optimize_passes, run_schedule, run_static
from clampopt.cli import main
from clampopt.io.config import load_config
from tests.conftest import variant, write_config

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def browser() -> str | None:
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


def run_browser(exe: str, page: Path, profile: Path, *args: str) -> subprocess.CompletedProcess:
    """Headless Chromium on ``page`` (no network, no first-run work, console on stderr)."""
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
           f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0", "--hide-scrollbars", *args,
           page.resolve().as_uri()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


class _Keys(HTMLParser):
    """``data-key`` elements and their text, from the DOM the browser rendered."""

    def __init__(self):
        super().__init__()
        self.values: dict[str, str] = {}
        self._open: list[tuple[str, list]] = []
        self.body: dict[str, str] = {}

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "body":
            self.body = a
        if "data-key" in a:
            self._open.append((a["data-key"], []))
        elif self._open:
            self._open.append(("", []))

    def handle_endtag(self, tag):
        if self._open:
            key, text = self._open.pop()
            if key:
                self.values[key] = "".join(text).strip()
            elif self._open:
                self._open[-1][1].extend(text)

    def handle_data(self, data):
        if self._open:
            self._open[-1][1].append(data)


@pytest.fixture(scope="module")
def study(tmp_path_factory, pocket_dict):
    """Two certified passes, their schedule, a static result and the modal sweep of the example
    (cheaper settings: three sampled positions, two levels)."""
    def edit(d):
        d["tool_path"]["pocket"]["lower_mm"] = [-100, -100, 140]
        d["analysis"]["sample_spacing_mm"] = 100

    root = tmp_path_factory.mktemp("report")
    d = variant(pocket_dict, edit)
    cfg = write_config(root, d, "pocket.yaml")
    case = load_config(cfg)
    results = root / "results"
    for run in run_optimize_passes(case, [1, 2], optimize_options(case, method="rays")):
        run.write(run.default_path(results))
    run_schedule(case, results, passes=[1, 2]).write(results / "pocket" / "schedule.h5")
    st = run_static(case, 1)
    st.write(results / "pocket" / "pass-001" / "static.h5")
    sweep = run_modal(case, "all")
    sweep.write(results / "pocket" / "modal_sweep.h5")
    return cfg, results / "pocket"


@pytest.mark.slow
def test_report_from_the_hdf5_files_alone(study, tmp_path, monkeypatch):
    cfg, folder = study
    moved = tmp_path / "elsewhere" / "pocket"  # another machine: only the result files
    shutil.copytree(folder, moved)
    out = tmp_path / "report.html"
    assert main(["report", str(moved), "-o", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text  # nothing fetched from the network
    assert len(re.findall(r'<img [^>]*src="data:image/png;base64,', text)) >= 6
    for section in ("What was analysed", "Clamping schedule", "Verdict per pass", "Modal sweep", "Warnings"):
        assert section in text
    assert "contact yield exceeded" in text  # the spherical tips run above P_y
    monkeypatch.setenv("CLAMPOPT_RESULTS_DIR", str(folder.parent))
    assert main(["report", str(cfg), "--pass", "1"]) == 0  # from the configuration: results/<stem>/report.html
    assert (folder / "report.html").exists()
    (tmp_path / "empty").mkdir()
    assert main(["report", str(tmp_path / "empty")]) == 2


@pytest.mark.slow
def test_report_renders_in_a_headless_browser(study, tmp_path):
    exe = browser()
    if exe is None:
        pytest.skip("no Chromium installed (apt-get install chromium): the browser test needs a real browser")
    cfg, folder = study
    page = tmp_path / "report.html"
    assert main(["report", str(folder), "-o", str(page)]) == 0
    dom = run_browser(exe, page, tmp_path / "profile-dom", "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    console = [line for line in dom.stderr.splitlines() if ":CONSOLE" in line]
    assert not console, f"console messages: {console}"
    keys = _Keys()
    keys.feed(dom.stdout)
    n_img = dom.stdout.count("<img ")
    assert keys.body.get("data-rendered") == "ok", f"images did not decode: {keys.body}"
    assert int(keys.body["data-images"]) == n_img >= 6
    for k in (1, 2):
        with h5py.File(folder / f"pass-{k:03d}" / "optimize.h5") as f:
            o = f["optimize"]
            assert keys.values[f"pass-{k}-norm"] == f"{o['norm_n'][()]:.0f}"
            assert keys.values[f"pass-{k}-forces"] == ", ".join(f"{v:.0f}" for v in o["clamp_forces_n"][()])
            assert keys.values[f"pass-{k}-verdict"] == ("STABLE" if o["stable"][()] else "UNSTABLE")
            ok = o["nonlinear/stable_at"][()]
            assert keys.values[f"pass-{k}-holds"] == f"{int(ok.sum())}/{len(ok)}"
            assert keys.values[f"pass-{k}-yield"] == f"{np.nanmax(o['yield_utilization'][()]):.1f}"
    with h5py.File(folder / "schedule.h5") as f:
        s = f["schedule"]
        assert keys.values["schedule-stable"] == f"{int(s['stable'][()].sum())} of {len(s['stable'][()])}"
        assert keys.values["schedule-norm-first"] == f"{np.linalg.norm(s['clamp_forces_n'][0]):.0f}"
    shot = tmp_path / "report.png"
    res = run_browser(exe, page, tmp_path / "profile-shot", "--window-size=1280,5200", f"--screenshot={shot}")
    assert res.returncode == 0 and shot.exists() and shot.stat().st_size > 50_000, res.stderr[-2000:]
    if os.environ.get("CLAMPOPT_TEST_ARTEFACTS"):
        dest = Path(os.environ["CLAMPOPT_TEST_ARTEFACTS"])
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, dest / "report_screenshot.png")


def test_report_gives_a_programs_axial_depth_not_nan(tmp_path):
    """A G-code run's report names the program's axial depth (its engagement), not 'a_p nan mm'."""
    from tests.test_toolpath import SMALL, gcode_config
    cfg = gcode_config(tmp_path, SMALL, edit=lambda d: d["analysis"].update(criterion="liftoff-restraint"))
    results = tmp_path / "results"
    assert main(["optimize", str(cfg), "--pass", "1", "--quiet"]) in (0, 4)
    assert main(["simulate", str(cfg), "--pass", "1", "--no-plots", "-o",
                 str(results / "case" / "pass-001" / "simulate.h5")]) == 0
    out = tmp_path / "report.html"
    assert main(["report", str(cfg), "-o", str(out)]) == 0
    html = out.read_text()
    assert "a_p nan" not in html and "a_p up to 5 mm (the program's engagement" in html
