"""The build cache: one build per key, nothing left by a failed or killed one."""

from __future__ import annotations

import pytest
from arcshade.sim.build_cache import cached_dir


def test_a_failed_build_leaves_nothing_and_a_killed_one_is_cleared(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path))
    kind = tmp_path / "thing"

    def fail(d):
        (d / "half").write_text("x")
        raise RuntimeError("tool failed")

    with pytest.raises(RuntimeError):
        cached_dir("thing", "k1", fail)
    assert sorted(p.name for p in kind.iterdir()) == ["k1.lock"]
    # a build killed outright (SIGKILL) leaves its folder; the next build of
    # the key, holding the key's lock, removes it, and no other key's
    (kind / ".k1.dead").mkdir()
    (kind / ".k1.dead" / "design.json").write_text("x")
    (kind / ".k2.running").mkdir()
    built = cached_dir("thing", "k1", lambda d: (d / "out").write_text("y"))
    assert (built / "out").read_text() == "y"
    assert sorted(p.name for p in kind.iterdir()) == [".k2.running", "k1", "k1.lock"]
    # built once: a second call does not build
    assert cached_dir("thing", "k1", fail) == built
