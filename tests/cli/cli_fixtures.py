"""Tiny data set and run shared by the CLI error and fuzz tests (fake physics, 11 nodes)."""

from __future__ import annotations

import pytest

from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.sim.config import SimConfig


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(data set, plsr run, a regular file, an empty directory) under one temporary root."""
    from cablefx.estimator.training import train

    root = tmp_path_factory.mktemp("cli")
    config = SimConfig(cable=CableSpec(n_segments=10), n_episodes=4, episode_duration=2.0, seed=1)
    generate(config, root / "ds", workers=1, progress=False, episode_fn=FakeEpisode())
    run = train(root / "ds", root / "run", model="plsr", representation="rf", m=4,
                progress=False, n_components=2)  # fmt: skip
    (root / "afile").write_text("not a directory\n")
    (root / "empty").mkdir()
    return {"ds": root / "ds", "run": run, "file": root / "afile", "empty": root / "empty",
            "root": root}  # fmt: skip


def one_line_error(capsys, rc: int, command: str | None = None) -> str:
    """The single stderr line of a failed command; fails unless there is exactly one."""
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    prefix = f"cablefx {command}: error: " if command else "cablefx"
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]
