"""Issue 14 item 4 (batch part): a batch killed mid-run (SIGINT, SIGKILL) and resumed loses
no finished clip, recomputes none, and leaves no half-written file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from batch_helpers import status_rows, walk_clips
from problems.batch.table import HEADER, StatusTable

N_CLIPS = 3
"""Clips per batch: 2 workers leave at least one unfinished when the first row is written."""


def _default_sigint() -> None:
    # a job started in the background by a shell inherits SIGINT ignored (and Python then
    # installs no KeyboardInterrupt handler): give the batch the terminal's default
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(clips_dir: Path, out: Path, workers: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "problems.batch", "contact", str(clips_dir / "*.h5"),
                             "--out", str(out), "--workers", str(workers), "--no-progress", "--", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)


def _rows_when(out: Path, n: int, proc: subprocess.Popen, timeout: float = 240) -> None:
    """Wait until the status table has at least ``n`` rows (the batch still running)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if (out / "status.csv").exists() and len(status_rows(out)) >= n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"no {n} rows after {timeout} s")


def _snapshot(out: Path) -> dict[str, tuple[int, int]]:
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.h5")}


def _check_complete(out: Path, clips: list[Path]) -> None:
    rows = status_rows(out)
    assert sorted(r["clip"] for r in rows) == sorted(map(str, clips)), "each clip exactly one row"
    assert all(r["status"] == "solved" for r in rows), rows
    assert not list(out.rglob("*.tmp")), "no temporary (half-written) file left"
    for r in rows:
        with h5py.File(out / r["output"]) as f:                  # every output complete and readable
            assert f.attrs["status"] == "solved" and len(f["t"]) > 0


@pytest.mark.slow
@pytest.mark.parametrize("sig, workers", [(signal.SIGINT, 2), (signal.SIGKILL, 1)], ids=["SIGINT", "SIGKILL"])
def test_killed_batch_resumes_without_loss_or_recomputation(tmp_path, sig, workers):
    clips = walk_clips(tmp_path / "clips", N_CLIPS)
    out = tmp_path / "out"
    proc = _start(tmp_path / "clips", out, workers)
    _rows_when(out, 1, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "rerun the same command to resume" in err, err
        assert "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    finished = status_rows(out)
    assert 1 <= len(finished) < N_CLIPS, "killed mid-run"
    before = _snapshot(out)
    assert set(before) >= {r["output"] for r in finished}
    resumed = _start(tmp_path / "clips", out, workers)
    stdout, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert f"({len(finished)} already in" in stdout
    _check_complete(out, clips)
    after = _snapshot(out)
    for r in finished:                                           # not recomputed: same file, untouched
        assert after[r["output"]] == before[r["output"]]
    assert status_rows(out)[:len(finished)] == finished


def test_torn_last_row_and_stale_temporary_are_dropped_on_resume(tmp_path):
    """What a SIGKILL in the middle of a write leaves (a partial row without its newline, an
    atomic_path temporary): the row's clip counts as unfinished, the temporary is removed."""
    from problems.batch.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "status.csv").write_text(HEADER + "contact,/x/a.h5,solved,,90.0,1.0,a.h5,2026-01-01T00:00:00Z\n"
                                    + "contact,/x/b.h5,sol")
    (out / ".b.h5.abc123.tmp").write_bytes(b"\x89HDF half")
    table = StatusTable.open(out / "status.csv", "contact")
    assert [r.clip for r in table.rows] == ["/x/a.h5"]
    assert (out / "status.csv").read_text().endswith("Z\n")
    (tmp_path / "hips.h5").write_text("not hdf5")
    assert main(["contact", str(tmp_path / "hips.h5"), "--out", str(out), "--workers", "1", "--no-progress"]) == 1
    assert not (out / ".b.h5.abc123.tmp").exists()
    assert [r["clip"] for r in status_rows(out)] == ["/x/a.h5", str(tmp_path / "hips.h5")]
    assert os.path.getsize(out / "status.csv") > 0


@pytest.mark.slow
def test_a_dead_worker_process_stops_the_batch_in_one_line_and_resume_completes(tmp_path):
    """A local worker killed from outside (as a crash in native code would end it): the
    batch stops with one line naming it (exit 1), keeps what finished, and a rerun completes."""
    psutil = pytest.importorskip("psutil")
    clips = walk_clips(tmp_path / "clips", N_CLIPS)
    out = tmp_path / "out"
    proc = _start(tmp_path / "clips", out, 2)
    _rows_when(out, 1, proc)
    workers = [c for c in psutil.Process(proc.pid).children() if "spawn_main" in " ".join(c.cmdline())]
    assert workers, "no worker process found"
    workers[0].kill()
    _, err = proc.communicate(timeout=120)
    lines = err.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and "a worker process died" in lines[0], err
    finished = status_rows(out)
    resumed = _start(tmp_path / "clips", out, 2)
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    _check_complete(out, clips)
    assert status_rows(out)[:len(finished)] == finished
