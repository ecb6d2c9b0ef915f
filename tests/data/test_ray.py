"""Scale-out over a local Ray instance (skipped when Ray is not installed)."""

from __future__ import annotations

import pytest

from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate

pytest.importorskip("ray")


@pytest.mark.slow  # starting a local Ray instance takes ~9 s on 2 cores
def test_ray_local_instance_gives_the_same_files(tmp_path, config):
    ref, out = tmp_path / "ref", tmp_path / "ray"
    generate(config, ref, workers=1, progress=False, episode_fn=FakeEpisode())
    s = generate(
        config,
        out,
        workers=2,
        ray_address="local",
        progress=False,
        episode_fn=FakeEpisode(unstable=(2,)),
    )
    assert s.backend == "ray" and s.n_finished == 5 and s.n_discarded == 1
    for p in (ref / "data").glob("*.parquet"):
        if p.name != "episode_000002.parquet":
            assert (out / "data" / p.name).read_bytes() == p.read_bytes()
    assert not (out / "data/episode_000002.parquet").exists()
