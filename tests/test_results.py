"""The results folder: written whole, with the umask's modes, and the user's own files kept across reruns."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from tripod_opt.outputs.results import (
    ResultsFolderError,
    check_results_folder,
    staged_folder,
    written_by_the_package,
)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_folders_follow_the_umask(tmp_path, umask_022):
    final = tmp_path / "results" / "exp"
    with staged_folder(final) as out:
        (out / "summary.json").write_text("{}\n")
    assert _mode(final) == 0o755 and _mode(final.parent) == 0o755
    assert _mode(final / "summary.json") == 0o644


def test_a_rerun_keeps_the_users_files_and_drops_stale_package_files(tmp_path):
    final = tmp_path / "exp"
    with staged_folder(final) as out:
        (out / "summary.json").write_text("first\n")
        (out / "trajectory_optimal.npz").write_bytes(b"old optimum")
    (final / "notes.txt").write_text("mine\n")
    (final / "mine").mkdir()
    (final / "mine" / "plot.png").write_bytes(b"my own figure")
    with staged_folder(final) as out:
        (out / "summary.json").write_text("second\n")
    assert (final / "summary.json").read_text() == "second\n"
    assert (final / "notes.txt").read_text() == "mine\n" and (final / "mine" / "plot.png").exists()
    assert not (final / "trajectory_optimal.npz").exists()  # the package's, from the older run
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp"]  # no staging or old folder left


def test_a_failed_rerun_leaves_the_old_folder_as_it_was(tmp_path):
    final = tmp_path / "exp"
    with staged_folder(final) as out:
        (out / "summary.json").write_text("first\n")
    (final / "notes.txt").write_text("mine\n")
    with pytest.raises(RuntimeError), staged_folder(final) as out:
        (out / "summary.json").write_text("second\n")
        raise RuntimeError("the run failed")
    assert sorted(p.name for p in final.iterdir()) == ["notes.txt", "summary.json"]
    assert (final / "summary.json").read_text() == "first\n"


@pytest.mark.parametrize(("name", "ours"), [
    ("summary.json", True), ("report.md", True), ("run.log", True), ("ipopt.log", True),
    ("trajectory_baseline.npz", True), ("zmp.png", True), ("gait_optimal.gif", True),
    ("notes.txt", False), ("summary.json.bak", False), ("trajectory.npz", False), ("mine", False),
])
def test_which_files_are_the_packages(name, ours):
    assert written_by_the_package(name) is ours


def test_the_check_names_what_is_wrong(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x\n")
    for root, words in ((a_file, "is a file"), (a_file / "below", "is a file")):
        with pytest.raises(ResultsFolderError, match=words):
            check_results_folder(root / "exp")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "exp").write_text("x\n")
    with pytest.raises(ResultsFolderError, match="not a folder"):
        check_results_folder(tmp_path / "taken" / "exp")
    check_results_folder(tmp_path / "fresh" / "deeper" / "exp")
    assert not (tmp_path / "fresh").exists()
