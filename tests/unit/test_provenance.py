"""The commit a manifest records: "+dirty" only for changes to the code, not to results."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from harness.experiment.batch import PACKAGE_DIR, _git_commit

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, check=True).stdout.strip()


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    (tmp_path / "harness").mkdir()
    (tmp_path / "harness" / "law.py").write_text("GAIN = 1\n")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "points.csv").write_text("a,b\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "first")
    return tmp_path


def test_results_written_into_the_repository_leave_the_code_clean(repo: Path) -> None:
    head = _git(repo, "rev-parse", "HEAD")
    assert _git_commit(repo / "harness") == head
    (repo / "results" / "points.csv").write_text("a,b\n1,2\n")  # what a --fresh run does
    (repo / "results" / "new.csv").write_text("c\n")
    assert _git_commit(repo / "harness") == head


def test_a_changed_code_file_is_dirty(repo: Path) -> None:
    (repo / "harness" / "law.py").write_text("GAIN = 2\n")
    assert _git_commit(repo / "harness") == _git(repo, "rev-parse", "HEAD") + "+dirty"


def test_outside_a_repository_there_is_no_commit(tmp_path: Path) -> None:
    assert _git_commit(tmp_path) is None


def test_the_package_directory_is_the_package() -> None:
    assert (PACKAGE_DIR / "experiment" / "batch.py").is_file()
