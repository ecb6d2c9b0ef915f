"""Generation: determinism, resume, discarded episodes, stats, errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, DataError
from cablefx.data import load_dataset
from cablefx.data.fake import FakeEpisode
from cablefx.data.format import episode_file
from cablefx.data.generate import generate


def _files(root):
    return {p.name: p.read_bytes() for p in sorted((root / "data").glob("*.parquet"))}


def test_same_seed_gives_byte_identical_files_with_1_and_2_workers(tmp_path, config):
    a, b = tmp_path / "a", tmp_path / "b"
    generate(config, a, workers=1, progress=False, episode_fn=FakeEpisode())
    s = generate(config, b, workers=2, progress=False, episode_fn=FakeEpisode())
    assert s.backend == "processes"
    fa, fb = _files(a), _files(b)
    assert len(fa) == config.n_episodes
    assert fa == fb
    assert (a / "meta/stats.json").read_bytes() == (b / "meta/stats.json").read_bytes()


def test_other_seed_gives_other_data(tmp_path, config):
    generate(config, tmp_path / "a", workers=1, progress=False, episode_fn=FakeEpisode())
    other = config.replace(seed=config.seed + 1)
    generate(other, tmp_path / "b", workers=1, progress=False, episode_fn=FakeEpisode())
    fa, fb = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert all(fa[k] != fb[k] for k in fa)


def test_layout_and_info(dataset_dir, config):
    info = json.loads((dataset_dir / "meta/info.json").read_text())
    assert info["schema_version"] == 1
    assert info["fps"] == 20.0
    assert info["seed"] == config.seed
    assert info["config"]["cable"]["n_segments"] == 4
    assert info["features"]["node_pos"]["shape"] == [5, 3]
    assert info["features"]["wrench"]["unit"] == "N, N·m"
    assert info["cablefx_version"]
    assert "numpy" in info["libraries"] and "pyarrow" in info["libraries"]
    assert info["total_episodes"] == 6 and info["total_frames"] == 120
    lines = (dataset_dir / "meta/episodes.jsonl").read_text().splitlines()
    recs = [json.loads(x) for x in lines]
    assert [r["index"] for r in recs] == list(range(6))
    assert all(r["file"] == episode_file(r["index"]) and r["n_frames"] == 20 for r in recs)
    assert recs[0]["meta"]["seed"] == config.seed
    assert not list(dataset_dir.rglob("*.cablefx-tmp"))


def test_resume_skips_finished_episodes(tmp_path, config):
    out, log = tmp_path / "ds", tmp_path / "calls.txt"
    generate(
        config.replace(n_episodes=6),
        out,
        workers=1,
        progress=False,
        episode_fn=FakeEpisode(unstable=(4,)),
    )
    before = {p: p.stat().st_mtime_ns for p in (out / "data").glob("*.parquet")}
    # Remove one finished episode's line: it must be recomputed, the rest skipped.
    lines = (out / "meta/episodes.jsonl").read_text().splitlines()
    (out / "meta/episodes.jsonl").write_text("\n".join(lines[:-1]) + "\n")
    s = generate(
        config.replace(n_episodes=6),
        out,
        workers=1,
        progress=False,
        episode_fn=FakeEpisode(unstable=(4,), call_log=str(log)),
    )
    assert log.read_text().split() == ["5"]  # not 4: discarded episodes are not retried
    assert s.n_new == 1 and s.n_skipped == 5 and s.n_finished == 5 and s.n_discarded == 1
    after = {p: p.stat().st_mtime_ns for p in (out / "data").glob("*.parquet")}
    assert {p: t for p, t in after.items() if p.name != "episode_000005.parquet"} == {
        p: t for p, t in before.items() if p.name != "episode_000005.parquet"
    }


def test_resume_recomputes_a_damaged_file_and_tolerates_a_torn_line(tmp_path, config):
    out, log = tmp_path / "ds", tmp_path / "calls.txt"
    generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode())
    good = (out / episode_file(2)).read_bytes()
    (out / episode_file(2)).write_bytes(good[:100])  # truncated
    with open(out / "meta/episodes.jsonl", "a") as fh:
        fh.write('{"index": 9, "fi')  # a writer killed mid-line
    s = generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode(call_log=str(log)))
    assert log.read_text().split() == ["2"]
    assert (out / episode_file(2)).read_bytes() == good
    assert s.n_finished == 6
    recs = [json.loads(x) for x in (out / "meta/episodes.jsonl").read_text().splitlines()]
    assert [r["index"] for r in recs] == list(range(6))


def test_config_mismatch_is_a_clear_error(dataset_dir, config):
    with pytest.raises(ConfigError, match=r"different settings: config\.cable\.mass"):
        generate(
            config.replace(cable=config.cable.__class__(n_segments=4, mass=2.0)),
            dataset_dir,
            workers=1,
            progress=False,
            episode_fn=FakeEpisode(),
        )
    with pytest.raises(ConfigError, match="seed"):
        generate(
            config.replace(seed=99),
            dataset_dir,
            workers=1,
            progress=False,
            episode_fn=FakeEpisode(),
        )


def test_not_a_dataset_is_refused(tmp_path, config):
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta/info.json").write_text("{not json")
    with pytest.raises(DataError, match="not valid JSON"):
        generate(config, tmp_path, workers=1, progress=False, episode_fn=FakeEpisode())


def test_unstable_and_nonfinite_episodes_are_logged_and_not_written(tmp_path, config, caplog):
    out = tmp_path / "ds"
    with caplog.at_level("WARNING", logger="cablefx.data"):
        s = generate(
            config,
            out,
            workers=2,
            progress=False,
            episode_fn=FakeEpisode(unstable=(1,), nonfinite=(3,)),
        )
    assert s.n_discarded == 2 and s.n_finished == 4
    assert not (out / episode_file(1)).exists() and not (out / episode_file(3)).exists()
    disc = [json.loads(x) for x in (out / "meta/discarded.jsonl").read_text().splitlines()]
    reasons = {d["index"]: d["reason"] for d in disc}
    assert "SimulationError" in reasons[1] and "non-finite" in reasons[3]
    assert "episode 1 discarded" in caplog.text and "episode 3 discarded" in caplog.text
    recs = [json.loads(x) for x in (out / "meta/episodes.jsonl").read_text().splitlines()]
    assert [r["index"] for r in recs] == [0, 2, 4, 5]
    assert load_dataset(out).episode_index == [0, 2, 4, 5]


def test_stats_and_summary_match_the_data(dataset_dir, config, capsys):
    stats = json.loads((dataset_dir / "meta/stats.json").read_text())
    ds = load_dataset(dataset_dir)
    fr = ds.frames()
    assert stats["n_frames"] == len(fr["time"]) == 120
    for name in ("node_pos", "wrench", "time"):
        st = stats["features"][name]
        np.testing.assert_allclose(st["mean"], fr[name].mean(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(st["std"], fr[name].std(axis=0), rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(st["min"], fr[name].min(axis=0))
        np.testing.assert_array_equal(st["max"], fr[name].max(axis=0))
    f = np.linalg.norm(fr["wrench"][:, :3], axis=1).mean()
    assert stats["derived"]["wrench_force_norm"]["mean"] == pytest.approx(f, rel=1e-12)
    s = generate(config, dataset_dir, workers=1, progress=True, episode_fn=FakeEpisode())
    out = capsys.readouterr().out
    assert s.mean_force == pytest.approx(f, rel=1e-12)
    assert "mean |F| =" in out and "mean |T| =" in out and "samples: 120" in out


def test_unwritable_output_directory(tmp_path, config):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match="cannot write to output directory"):
        generate(config, blocker / "ds", workers=1, progress=False, episode_fn=FakeEpisode())


def test_bad_workers(tmp_path, config):
    with pytest.raises(ConfigError, match="workers"):
        generate(config, tmp_path, workers=0, progress=False, episode_fn=FakeEpisode())


def test_ray_missing_is_a_clear_error(tmp_path, config, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` fail
    with pytest.raises(ConfigError, match=r"pip install 'cablefx\[ray\]'"):
        generate(config, tmp_path, ray_address="local", progress=False, episode_fn=FakeEpisode())
