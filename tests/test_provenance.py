"""Tests of cohesive_rheology.provenance: the code version and the estimator-version rule."""

from __future__ import annotations

import subprocess

import pytest

from cohesive_rheology import provenance as pv


def _git_ok() -> bool:
    try:
        r = subprocess.run(["git", "rev-parse", "--verify", "--quiet", pv.ESTIMATOR_COMMIT + "~1"],
                           cwd=pv._ROOT, capture_output=True, text=True, timeout=10)
    except OSError:
        return False
    return r.returncode == 0


@pytest.mark.skipif(not _git_ok(), reason="needs the project's git history")
def test_estimator_follows_git_ancestry():
    """The estimator commit itself and its descendants (HEAD) made 'current' errors, its parent
    'v0'; a dirty tree counts as its commit."""
    parent = subprocess.run(["git", "rev-parse", "--short", pv.ESTIMATOR_COMMIT + "~1"],
                            cwd=pv._ROOT, capture_output=True, text=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=pv._ROOT,
                          capture_output=True, text=True).stdout.strip()
    assert pv.error_estimator(f"0.1.0+git.{pv.ESTIMATOR_COMMIT}", on_unknown="raise") == "current"
    assert pv.error_estimator(f"0.1.0+git.{head}-dirty", on_unknown="raise") == "current"
    assert pv.error_estimator(f"0.1.0+git.{parent}", on_unknown="raise") == "v0"


def test_estimator_without_a_commit_or_without_git(monkeypatch):
    """No commit in the version, no git, an unknown commit: 'current' with a warning that says
    why, or ValueError with on_unknown='raise'."""
    with pytest.warns(UserWarning, match="names no commit"):
        assert pv.error_estimator("0.1.0") == "current"
    with pytest.raises(ValueError, match="names no commit"):
        pv.error_estimator("0.1.0", on_unknown="raise")

    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")

    pv._is_ancestor.cache_clear()
    monkeypatch.setattr(pv.subprocess, "run", no_git)
    try:
        with pytest.warns(UserWarning, match="git cannot compare"):
            assert pv.error_estimator("0.1.0+git.abcdef1") == "current"
        with pytest.raises(ValueError, match="git cannot compare"):
            pv.error_estimator("0.1.0+git.abcdef1", on_unknown="raise")
        assert pv.error_estimator("0.1.0+git.abcdef1", on_unknown="ignore") == "current"
    finally:
        pv._is_ancestor.cache_clear()
    with pytest.raises(ValueError, match="on_unknown"):
        pv.error_estimator("0.1.0", on_unknown="maybe")


def test_unknown_commit_is_not_guessed():
    """A commit the checkout does not hold is reported, not classified."""
    with pytest.raises(ValueError, match="cannot compare"):
        pv.error_estimator("0.1.0+git.0000000deadbeef", on_unknown="raise")
