"""Helpers shared by the CLI tests: a tiny fake data set, and the one-line error check."""

from __future__ import annotations

from pathlib import Path

from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.sim.config import SimConfig


def fake_data(out: Path, n_episodes: int) -> Path:
    """Write a fake-physics data set (11 nodes, 2 s episodes, seed 1) to ``out``; return it."""
    config = SimConfig(
        cable=CableSpec(n_segments=10), n_episodes=n_episodes, episode_duration=2.0, seed=1
    )
    generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode())
    return out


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


def fails_with(capsys, argv: list[str], *needles: str) -> str:
    """Run ``cablefx argv``; check it fails with one error line naming every needle."""
    from cablefx.cli import main

    line = one_line_error(capsys, main(argv), argv[0])
    for needle in needles:
        assert needle in line, (needle, line)
    return line
