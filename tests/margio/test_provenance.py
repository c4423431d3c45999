"""The commit that runs and benchmarks record: marked when the code that ran was not it."""
import shutil
import subprocess

import pytest

from margio.files import source_commit

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(repo, *args):
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True)


def test_source_commit_marks_uncommitted_changes(tmp_path):
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    _git(tmp_path, "add", "a.py")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "a")
    _git(tmp_path, "tag", "v1")                       # a tag must not replace the hash
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "--short=7", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert source_commit(tmp_path) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert source_commit(tmp_path) == head + "+dirty"
    (tmp_path / "new.py").write_text("untracked\n")    # untracked files are not the code that ran
    (tmp_path / "a.py").write_text("x = 1\n")
    assert source_commit(tmp_path) == head


def test_source_commit_outside_git(tmp_path):
    assert source_commit(tmp_path) is None
