"""A run killed with SIGKILL loses only the episodes in flight; re-running completes it."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate

N_EPISODES = 10

SCRIPT = textwrap.dedent(
    """
    import sys
    from cablefx.config.cable import CableSpec
    from cablefx.data.fake import FakeEpisode
    from cablefx.data.generate import generate
    from cablefx.sim.config import SimConfig

    if __name__ == "__main__":
        out, log = sys.argv[1], sys.argv[2]
        cfg = SimConfig(cable=CableSpec(n_segments=4), n_episodes={n}, episode_duration=1.0, seed=3)
        generate(cfg, out, workers=2, progress=False,
                 episode_fn=FakeEpisode(sleep=0.4, call_log=log))
    """
).format(n=N_EPISODES)


def _finished(out):
    path = out / "meta/episodes.jsonl"
    if not path.exists():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.endswith("}")]


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX process groups")
def test_sigkill_then_rerun_loses_nothing_finished(tmp_path, config):
    out, log = tmp_path / "ds", tmp_path / "calls.txt"
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    # Own session, so that SIGKILL reaches the driver and its worker processes, and only them.
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), str(log)], start_new_session=True
    )
    try:
        deadline = time.monotonic() + 60
        while len(_finished(out)) < 3:
            assert proc.poll() is None, "generation ended before it could be killed"
            assert time.monotonic() < deadline, "no episode finished within 60 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    killed = {r["index"]: r for r in _finished(out)}
    assert 3 <= len(killed) < N_EPISODES
    snapshot = {}
    for i, rec in killed.items():
        p = out / rec["file"]
        st = p.stat()
        snapshot[i] = (st.st_ino, st.st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
        assert snapshot[i][2] == rec["sha256"]

    log.write_text("")
    cfg = config.replace(n_episodes=N_EPISODES)
    s = generate(cfg, out, workers=2, progress=False, episode_fn=FakeEpisode(call_log=str(log)))

    recomputed = {int(x) for x in log.read_text().split()}
    assert not recomputed & set(killed), "finished episodes were recomputed"
    assert recomputed == set(range(N_EPISODES)) - set(killed)
    recs = _finished(out)
    assert [r["index"] for r in recs] == list(range(N_EPISODES))  # all present, none twice
    assert s.n_finished == N_EPISODES and s.n_skipped == len(killed)
    for i, (ino, mtime, sha) in snapshot.items():
        p = out / recs[i]["file"]
        st = p.stat()
        assert (st.st_ino, st.st_mtime_ns) == (ino, mtime)
        assert hashlib.sha256(p.read_bytes()).hexdigest() == sha
    assert not list(out.rglob("*.cablefx-tmp"))
    # And the result is exactly what an uninterrupted run gives.
    ref = tmp_path / "ref"
    generate(cfg, ref, workers=1, progress=False, episode_fn=FakeEpisode())
    for p in (ref / "data").glob("*.parquet"):
        assert (out / "data" / p.name).read_bytes() == p.read_bytes()
