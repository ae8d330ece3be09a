"""Figure jobs split over processes (outputs/drawing.py, draw_all): every file written whole, errors surface."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from tripod_opt.outputs.drawing import draw_all, new_figure, save_figure


def _figure(path: Path, fail: bool = False) -> Path:
    fig = new_figure(2.0, 2.0)
    fig.subplots().plot([0, 1], [0, 1])
    if fail:
        raise ValueError(f"cannot draw {path.name}")
    return save_figure(fig, path)


def _pid_figure(path: Path) -> Path:
    path.with_suffix(".pid").write_text(str(os.getpid()))
    return _figure(path)


def test_every_job_runs_once_and_writes_its_file(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    # draw_all forks only while this process runs one thread; a thread an earlier test left in this pytest
    # worker (a Dask or browser client) would turn it serial, so the fork branch is pinned here and the serial
    # one has its own test (test_with_another_thread_alive_it_draws_serially)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    jobs = [lambda k=k: _pid_figure(tmp_path / f"f{k}.png") for k in range(5)]
    draw_all(jobs, workers=2)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [f"f{k}.png" for k in range(5)]
    pids = {p.read_text() for p in tmp_path.glob("*.pid")}
    if hasattr(os, "fork"):
        assert len(pids) == 2 and str(os.getpid()) in pids  # this process and one child
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def test_a_failing_job_in_a_child_raises_here_and_leaves_no_partial_file(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(threading, "active_count", lambda: 1)  # the fork branch, as above
    jobs = [lambda: _figure(tmp_path / "ok.png"), lambda: _figure(tmp_path / "bad.png", fail=True)]
    with pytest.raises(ValueError, match="cannot draw bad.png"):
        draw_all(jobs, workers=2)  # the failing job is the child's: re-run here, its error raised here
    assert (tmp_path / "ok.png").is_file() and not (tmp_path / "bad.png").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_with_another_thread_alive_it_draws_serially(tmp_path, monkeypatch):
    """fork() copies only the calling thread: a lock another thread holds would stay locked in the child."""
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        draw_all([lambda k=k: _pid_figure(tmp_path / f"f{k}.png") for k in range(3)], workers=2)
    finally:
        stop.set()
        worker.join()
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [f"f{k}.png" for k in range(3)]
    assert {p.read_text() for p in tmp_path.glob("*.pid")} == {str(os.getpid())}
