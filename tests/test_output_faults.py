"""Output faults: a failed write is exit 5 naming the path and the reason, the earlier file
intact and no temporary file left; result file and plots all-or-none; two runs on one output
do not interleave; a killed run's temporary files are removed by the next run; an unusable
kernel cache falls back to a private one."""

from __future__ import annotations

import errno
import fcntl
import os
import threading
import time

import pytest

import clampopt
from clampopt.cli import main
from clampopt.cli._common import EXIT_CANNOT_WRITE
from clampopt.io import atomic, plots, results
from tests.conftest import POCKET


def _hidden(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _static(out, *more):
    return main(["static", str(POCKET), "-o", str(out), *more])


@pytest.fixture
def earlier(tmp_path):
    """A good result file and plot from an earlier run."""
    out = tmp_path / "o" / "static.h5"
    assert _static(out) == 0
    return out, out.read_bytes(), out.with_suffix(".png").read_bytes()


def test_disk_full_while_writing_the_result(earlier, monkeypatch, capsys):
    out, h5, png = earlier

    def full(*args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results, "write_static", full)
    assert _static(out) == EXIT_CANNOT_WRITE == 5
    err = capsys.readouterr().err
    assert str(out) in err and "No space left on device" in err and "earlier file there is intact" in err
    assert "Traceback" not in err
    assert out.read_bytes() == h5 and out.with_suffix(".png").read_bytes() == png
    assert _hidden(out.parent) == []


def test_plot_failure_writes_neither_file(earlier, monkeypatch, capsys):
    """The result file is written before its plot; the plot fails: the new result file is not
    put in place either (the earlier pair stays together)."""
    out, h5, png = earlier

    def broken(path, *args, **kw):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(plots, "static_forces", broken)
    assert _static(out, "--clamp-forces", "7000,5000") == 5
    err = capsys.readouterr().err
    assert "static.png" in err and "Permission denied" in err
    assert out.read_bytes() == h5 and out.with_suffix(".png").read_bytes() == png
    assert _hidden(out.parent) == []


def test_stale_temporaries_of_a_killed_run_are_removed(earlier):
    out, _, _ = earlier
    left = [out.parent / ".static.h5.k1ll3d.h5.tmp", out.parent / ".static.png.x9.png.tmp"]
    for p in left:
        p.write_bytes(b"half-written")
    assert _static(out, "--no-plots") == 0
    assert _hidden(out.parent) == []


def _hold_lock(folder):
    fh = open(folder / results.LOCK_NAME, "a+b")
    fcntl.flock(fh, fcntl.LOCK_EX)
    return fh


def test_output_held_by_another_run_is_refused_after_the_timeout(earlier, monkeypatch, capsys):
    out, h5, _ = earlier
    monkeypatch.setattr(atomic, "LOCK_TIMEOUT_S", 0.3)
    fh = _hold_lock(out.parent)
    try:
        assert _static(out, "--no-plots", "--clamp-forces", "7000,5000") == 5
    finally:
        fh.close()
    err = capsys.readouterr().err
    assert "another clampopt run" in err and str(out.parent) in err
    assert out.read_bytes() == h5


def test_a_run_waits_for_the_other_and_then_writes(earlier):
    out, h5, _ = earlier
    fh = _hold_lock(out.parent)
    threading.Timer(0.5, fh.close).start()
    t0 = time.perf_counter()
    assert _static(out, "--no-plots", "--clamp-forces", "7000,5000") == 0
    assert time.perf_counter() - t0 >= 0.5
    assert out.read_bytes() != h5


def test_two_writers_do_not_interleave(tmp_path):
    """Two output sets on the same files, each pausing between its two files: the final pair
    comes from one writer (both say the same)."""
    a, b = tmp_path / "r.h5", tmp_path / "r.png"

    def writer(tag):
        with results.output_set():
            with results.atomic_path(a) as tmp:
                tmp.write_text(tag)
            time.sleep(0.3)
            with results.atomic_path(b) as tmp:
                tmp.write_text(tag)

    threads = [threading.Thread(target=writer, args=(t,)) for t in "12"]
    for t in threads:
        t.start()
        time.sleep(0.05)
    for t in threads:
        t.join()
    assert a.read_text() == b.read_text() == "2"  # the second waited for the first, then won
    assert _hidden(tmp_path) == []


def test_unusable_kernel_cache_falls_back_to_a_private_one(monkeypatch, capsys):
    import tempfile

    # setenv first so that the teardown restores the variable's absence: delenv of an unset name
    # records nothing, and the private folder the fallback sets (and this test removes) leaked into
    # every later subprocess, which then compiled every kernel anew (test_study's make runs: 32 s a chunk)
    monkeypatch.setenv("NUMBA_CACHE_DIR", "set-by-the-test")
    monkeypatch.delenv("NUMBA_CACHE_DIR")

    def refused(*args, **kw):
        raise PermissionError(errno.EACCES, "Permission denied")

    real_mkdtemp = tempfile.mkdtemp
    made = []
    monkeypatch.setattr(tempfile, "TemporaryFile", refused)
    monkeypatch.setattr(tempfile, "mkdtemp", lambda **kw: made.append(real_mkdtemp(**kw)) or made[-1])
    clampopt._kernel_cache_fallback()
    err = capsys.readouterr().err
    assert os.environ["NUMBA_CACHE_DIR"] == made[0] and os.path.isdir(made[0])
    assert "notice" in err and "Permission denied" in err and made[0] in err
    os.rmdir(made[0])
