"""The log's ``git_revision``: the commit of the checkout the package was imported from, never that of
another project's repository it happens to be installed in; git's own answer in a plain checkout, a
worktree, with packed refs, detached.

Real git repositories in temporary folders, and a copy of the package imported by a new Python.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from suspension_sim import log

PACKAGE = Path(log.__file__).resolve().parent

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(cwd: Path, *args: str) -> str:
    out = subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@example.com", *args], cwd=cwd,
                         capture_output=True, text=True, check=True)
    return out.stdout.strip()


def _repository(path: Path) -> Path:
    path.mkdir(parents=True)
    _git(path, "init", "-q")
    (path / "README").write_text("theirs\n")
    _git(path, "add", "README")
    _git(path, "commit", "-q", "-m", "first")
    return path


def _revision_of_copy(site: Path, cwd: Path) -> tuple[str, str]:
    """``git_revision()`` and the module's file, in a new Python importing the package copied to ``site``."""
    # the data folders' links followed, as a wheel carries them
    shutil.copytree(PACKAGE, site / "suspension_sim", ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1")
    out = subprocess.run([sys.executable, "-c", "from suspension_sim import log; print(log.git_revision()); "
                          "print(log.__file__)"], cwd=cwd, env=env, capture_output=True, text=True, check=True)
    revision, module = out.stdout.split()
    return revision, module


def test_installed_inside_another_repository_is_not_its_revision(tmp_path):
    theirs = _repository(tmp_path / "theirs")
    site = theirs / ".venv" / "lib" / "site-packages"   # a virtual environment inside their repository
    site.mkdir(parents=True)
    revision, module = _revision_of_copy(site, cwd=theirs)
    assert Path(module).resolve().is_relative_to(site.resolve())   # the copy was imported, not this checkout
    assert _git(site, "rev-parse", "HEAD")                         # git itself would answer their HEAD there
    assert revision == "unknown"


def test_a_checkout_of_the_package_reports_its_head_and_changes(tmp_path):
    repo = _repository(tmp_path / "checkout")
    head = _git(repo, "rev-parse", "HEAD")
    revision, module = _revision_of_copy(repo, cwd=tmp_path)
    assert Path(module).resolve().is_relative_to(repo.resolve())
    assert revision == head             # the package's files are untracked there: not a change
    (repo / "README").write_text("changed\n")
    assert log._revision(log._start_status(repo)) == head + "-dirty"


@pytest.mark.parametrize("layout", ["loose", "packed", "detached", "worktree"])
def test_the_revision_is_git_rev_parse_in_every_layout(tmp_path, layout):
    repo = _repository(tmp_path / "repo")
    (repo / "README").write_text("second\n")
    _git(repo, "commit", "-q", "-am", "second")
    root = repo
    if layout == "packed":
        _git(repo, "pack-refs", "--all")
        assert not (repo / ".git" / "refs" / "heads" / _git(repo, "branch", "--show-current")).exists()
    elif layout == "detached":
        _git(repo, "checkout", "-q", "HEAD~1")
    elif layout == "worktree":
        root = tmp_path / "tree"
        _git(repo, "worktree", "add", "-q", "-b", "other", str(root), "HEAD~1")
        assert (root / ".git").is_file()
    assert log._revision(log._start_status(root)) == _git(root, "rev-parse", "HEAD")


def test_no_git_folder_no_git_asked(tmp_path):
    assert log._start_status(tmp_path) is None
    assert log._revision(None) == "unknown"
