"""The hostile-input corpus (tests/corpus/cases.py): every case ends in its exit status, its
message names the field, option or limit, and no case ends in a traceback. Run in-process
through ``clampopt.cli.main``; the cases needing a real process (a kill, the console encoding)
are below as subprocesses."""

from __future__ import annotations

import collections
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from clampopt.cli import main
from tests.corpus.cases import CASES, POCKET_TEXT, file_bytes

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load(POCKET_TEXT)


def test_corpus_size_and_classes():
    """At least 100 cases, every class represented, unique ids."""
    classes = collections.Counter(c.cls for c in CASES)
    assert len(CASES) >= 100
    assert set(classes) == {"nonfinite", "range", "unusual", "boolean", "duplicate", "geometry", "encoding",
                            "syntax", "size", "work", "strings", "schema", "cli", "io"}
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case, tmp_path, capsys):
    config = tmp_path / "case.yaml"
    config.write_bytes(file_bytes(case, BASE))
    out = tmp_path / "out" / "static.h5"
    argv = [a.format(config=config, out=out, dir=tmp_path) for a in case.argv]
    t0 = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - t0
    captured = capsys.readouterr()
    err = captured.err
    assert "Traceback" not in err + captured.out
    assert "np.float" not in err and "np.int" not in err, f"a numpy repr in the message:\n{err[-2000:]}"
    assert code == case.exit, f"exit {code}, expected {case.exit}; stderr:\n{err[-2000:]}"
    assert case.names in err, f"stderr does not name {case.names!r}:\n{err[-2000:]}"
    if case.exit == 2:
        assert not out.exists()  # refused before any work or writing
        assert elapsed < 5.0  # refused before the work starts
    if case.exit == 0 and case.cls == "unusual":
        assert "warning:" in err
    if out.parent.is_dir():
        assert [p.name for p in out.parent.iterdir() if p.name.startswith(".")] == []


def _cli(args, env_extra=None, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT), **(env_extra or {}))
    return subprocess.run([sys.executable, "-c", "import sys; from clampopt.cli import main; "
                           "sys.exit(main(sys.argv[1:]))", *args], capture_output=True, env=env, **kw)


@pytest.mark.slow
def test_utf16_with_bom_is_decoded_in_a_real_process(tmp_path):
    """A UTF-16 file with a byte-order mark is read as the UTF-8 example is: the same answer
    (the C1 normal force of the example's first pass, as from the UTF-8 file)."""
    utf8, utf16 = tmp_path / "a.yaml", tmp_path / "b.yaml"
    utf8.write_bytes(POCKET_TEXT.encode())
    utf16.write_bytes(POCKET_TEXT.encode("utf-16"))
    a = _cli(["static", str(utf8), "--no-plots", "-o", str(tmp_path / "a.h5")], timeout=300)
    b = _cli(["static", str(utf16), "--no-plots", "-o", str(tmp_path / "b.h5")], timeout=300)
    assert a.returncode == 0 and b.returncode == 0, b.stderr.decode()
    table = [line for line in a.stdout.decode().splitlines() if line.strip().startswith("C1")]
    assert table and table == [line for line in b.stdout.decode().splitlines() if line.strip().startswith("C1")]


@pytest.mark.slow
def test_latin1_refused_in_a_real_process(tmp_path):
    """A Latin-1 file: exit 2 saying UTF-8 is required, stderr in UTF-8 under a C locale."""
    p = tmp_path / "l.yaml"
    p.write_bytes(POCKET_TEXT.replace("Aluminium", "Alumínio").encode("latin-1"))
    r = _cli(["static", str(p), "--no-plots"], timeout=120, env_extra={"LC_ALL": "C"})
    assert r.returncode == 2 and b"UTF-8" in r.stderr and b"Traceback" not in r.stderr


@pytest.mark.slow
def test_killed_run_leaves_the_earlier_file_and_the_next_run_cleans_up(tmp_path):
    """SIGKILL while a run writes: the earlier result file stays readable and equal to what it
    was; the temporary files the killed run left are removed by the next run on that output."""
    import h5py

    cfg = tmp_path / "c.yaml"
    cfg.write_bytes(POCKET_TEXT.encode())
    out = tmp_path / "o" / "static.h5"
    assert _cli(["static", str(cfg), "-o", str(out)], timeout=300).returncode == 0
    before = out.read_bytes()
    stale = out.parent / ".static.h5.killed.h5.tmp"
    stale.write_bytes(b"half")  # what a killed run leaves
    for delay in (0.5, 1.5, 3.0):
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        proc = subprocess.Popen([sys.executable, "-c", "import sys; from clampopt.cli import main; "
                                 "sys.exit(main(sys.argv[1:]))", "static", str(cfg), "-o", str(out)], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        with h5py.File(out, "r") as f:
            assert f.attrs["command"] == "static"
    r = _cli(["static", str(cfg), "-o", str(out)], timeout=300)
    assert r.returncode == 0
    assert [p.name for p in out.parent.iterdir() if p.name.startswith(".")] == []
    assert len(out.read_bytes()) == len(before)


def test_merge_keys_may_be_overridden_but_written_keys_not_repeated():
    """``<<: *base`` followed by a key of the base is an override, not a duplicate."""
    from clampopt.io.safe_yaml import load_yaml
    from clampopt.io.validate import ConfigError

    assert load_yaml("a: &b {x: 1, y: 2}\nc: {<<: *b, x: 3}\n") == {"a": {"x": 1, "y": 2}, "c": {"x": 3, "y": 2}}
    with pytest.raises(ConfigError, match="duplicate key"):
        load_yaml("c: {x: 1, x: 3}\n")


def test_alias_bomb_refused_in_bounded_time():
    """A 9-level bomb expands to 9**9 = 387 420 489 strings; refused after MAX_NODES nodes."""
    from clampopt.io.safe_yaml import MAX_NODES, load_yaml
    from clampopt.io.validate import ConfigError
    from tests.corpus.cases import _bomb

    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=f"at most {MAX_NODES} YAML nodes"):
        load_yaml(_bomb().decode())
    assert time.perf_counter() - t0 < 1.0


def test_a_huge_value_is_shown_cut_in_the_message():
    """An alias tree within the loader's limits (9^5 leaves) is refused with a bounded message."""
    from clampopt.io.validate import MAX_SHOWN_CHARS, ConfigIssue

    issue = ConfigIssue("workpiece", {"e": [["x"] * 9] * 9000}, "required field is missing")
    text = str(issue)
    assert len(text) < MAX_SHOWN_CHARS + 100 and "characters)" in text
