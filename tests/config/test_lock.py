"""Regression tests of issue 17 class 7: one writer per output directory."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from tests.data.conftest import tiny_config

from cablefx.cli import main
from cablefx.config.errors import ConfigError
from cablefx.config.lock import LOCK_NAME, output_lock
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.data.load import load_dataset

HOLD = (
    "import sys, time; from cablefx.config.lock import output_lock\n"
    "with output_lock(sys.argv[1], 'holder'):\n"
    "    print('held', flush=True); time.sleep(float(sys.argv[2]))\n"
)


def _holder(directory, seconds):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(directory), str(seconds)],
                         stdout=subprocess.PIPE, text=True, env=env)  # fmt: skip
    assert p.stdout.readline().strip() == "held"
    return p


def test_second_writer_in_the_same_process_refuses(tmp_path):
    with output_lock(tmp_path / "ds", "first"):
        with pytest.raises(ConfigError, match="in use by first .*--wait"):
            generate(tiny_config(1), tmp_path / "ds", workers=1, progress=False,
                     episode_fn=FakeEpisode())  # fmt: skip
    # Released: the same call now succeeds, and the lock file does not disturb the data set.
    generate(tiny_config(1), tmp_path / "ds", workers=1, progress=False, episode_fn=FakeEpisode())
    assert len(load_dataset(tmp_path / "ds")) == 1


def test_simulate_into_a_busy_directory_is_one_line(tmp_path, capsys):
    p = _holder(tmp_path / "ds", 30)
    try:
        rc = main(["simulate", "--out", str(tmp_path / "ds"), "--episodes", "1", "--duration",
                   "0.2", "--workers", "1", "--no-progress"])  # fmt: skip
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "in use by holder (pid" in err[0]
    finally:
        p.kill()
        p.wait()


def test_wait_blocks_until_the_other_writer_is_done(tmp_path):
    p = _holder(tmp_path / "ds", 1.0)
    messages = []
    t0 = time.perf_counter()
    with output_lock(tmp_path / "ds", "second", wait=True, on_wait=messages.append):
        waited = time.perf_counter() - t0
    p.wait()
    assert waited > 0.3 and len(messages) == 1 and "waiting" in messages[0]
    summary = generate(tiny_config(1), tmp_path / "ds", workers=1, progress=False,
                       episode_fn=FakeEpisode(), wait=True)  # fmt: skip
    assert summary.n_finished == 1


def test_a_killed_writer_leaves_no_stale_lock(tmp_path):
    p = _holder(tmp_path / "ds", 60)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert (tmp_path / "ds" / LOCK_NAME).exists()  # the file stays, the lock does not
    with output_lock(tmp_path / "ds", "next"):
        pass


def test_reproduce_refuses_a_busy_results_folder(tmp_path, capsys):
    p = _holder(tmp_path / "results", 30)
    try:
        rc = main(["reproduce", "--out", str(tmp_path / "results"), "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "in use by holder" in err[0]
    finally:
        p.kill()
        p.wait()


def test_simulate_wait_resumes_after_the_other_writer(tmp_path, capsys, monkeypatch):
    import functools

    import cablefx.data.generate as gen

    monkeypatch.setattr(gen, "generate", functools.partial(gen.generate, episode_fn=FakeEpisode()))
    p = _holder(tmp_path / "ds", 1.0)
    rc = main(["simulate", "--out", str(tmp_path / "ds"), "--episodes", "1", "--duration", "0.2",
               "--workers", "1", "--no-progress", "--wait"])  # fmt: skip
    p.wait()
    assert rc == 0 and "waiting" in capsys.readouterr().err
    assert len(load_dataset(tmp_path / "ds")) == 1
