"""The CLI tables say what they mean (issue 18): one name per quantity across commands, a
contact that is lifted off for good shown as such, slip path and drift apart, verdicts in words."""

from __future__ import annotations

from clampopt.cli import main
from tests.conftest import variant, write_config


def test_tables_name_each_quantity_once_and_verdicts_in_words(pocket_dict, tmp_path, capsys):
    cfg = write_config(tmp_path, variant(pocket_dict, lambda d: d["analysis"].update(sample_spacing_mm=100)))
    assert main(["simulate", str(cfg), "--clamp-forces", "6830,4330", "--nonlinear", "--no-plots"]) == 0
    sim = capsys.readouterr().out
    assert "min P, linear response (N)" in sim  # the linear model's force: may go negative
    assert "slip path per rev (um)" in sim and "drift per rev (um)" in sim
    rows = {line.split()[0]: line for line in sim.splitlines() if line.strip().startswith(("L2", "L3"))}
    assert "lifted off throughout" in rows["L2"].split("  ", 1)[-1] or "separates" in rows["L2"]
    assert "UNSTABLE: fails at 3 of 3 positions" in sim and "(holds at" not in sim
    assert main(["stability", str(cfg), "--clamp-forces", "6830,4330", "--criterion", "liftoff-restraint",
                 "--no-plots"]) == 3
    st = capsys.readouterr().out
    assert "min P, Hertz law at linear d_z (N)" in st and "min P(t) (N)" not in st
    assert "UNSTABLE (liftoff-restraint criterion); limiting: lift-off at L2" in st
    assert "restraint at restraint" not in st


def test_limiting_reads_as_words():
    from clampopt.runs._common import limiting_text

    assert limiting_text("restraint", "restraint") == "restraint (the fixture as a whole)"
    assert limiting_text("slip", "L2") == "local slip at L2"
    assert limiting_text("nonlinear drift", "workpiece") == "nonlinear drift (workpiece)"
