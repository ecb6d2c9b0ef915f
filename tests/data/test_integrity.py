"""Regression tests of issue 17 class 4 (load_dataset checks integrity) and the loading half of
class 8 (no episode shorter than two frames)."""

from __future__ import annotations

import numpy as np
import pytest
from tests.data.corrupt import edit_episode, flip_byte, records, rerecord, write_records

from cablefx.config.errors import DataError
from cablefx.data.format import STATS_PATH
from cablefx.data.load import load_dataset

N_NODES = 5  # tests/data/conftest.py: tiny_config


def _file(root, index=1):
    return root / records(root)[index]["file"]


def test_clean_data_set_loads_with_and_without_verify(dataset_dir):
    a, b = load_dataset(dataset_dir), load_dataset(dataset_dir, verify=False)
    assert len(a) == len(b) == 6
    for ea, eb in zip(a.episodes, b.episodes, strict=True):
        assert all(np.array_equal(ea[k], eb[k]) for k in ea)


@pytest.mark.parametrize("offset", [200, 1000, 3000, -600, -40])
def test_single_byte_flip_is_refused(dataset_dir, offset):
    flip_byte(_file(dataset_dir), offset)
    with pytest.raises(DataError, match="SHA-256|cannot read|column"):
        load_dataset(dataset_dir)


def test_truncated_file_is_refused_even_without_verify(dataset_dir):
    f = _file(dataset_dir)
    f.write_bytes(f.read_bytes()[:-100])
    for verify in (True, False):
        with pytest.raises(DataError, match="truncated or replaced"):
            load_dataset(dataset_dir, verify=verify)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("column", ["node_pos", "wrench", "tau", "clamp_twist", "time"])
def test_non_finite_row_is_refused(dataset_dir, column, value):
    def edit(a):
        a[column].reshape(len(a[column]), -1)[7, 0] = value

    edit_episode(dataset_dir, 2, edit, N_NODES)
    with pytest.raises(DataError, match="non-finite"):
        load_dataset(dataset_dir)


def test_x1000_wrench_is_refused_by_the_recorded_statistics(dataset_dir):
    edit_episode(dataset_dir, 0, lambda a: a["wrench"].__imul__(1000.0), N_NODES)
    with pytest.raises(DataError, match="outside the range recorded"):
        load_dataset(dataset_dir)


def test_x1000_wrench_is_refused_without_statistics_by_the_cable_weight(dataset_dir):
    edit_episode(dataset_dir, 0, lambda a: a["wrench"].__imul__(1000.0), N_NODES)
    (dataset_dir / STATS_PATH).unlink()
    with pytest.raises(DataError, match="cable's weight"):
        load_dataset(dataset_dir)


def test_absurd_positions_and_quaternions_are_refused_without_statistics(dataset_dir):
    (dataset_dir / STATS_PATH).unlink()
    edit_episode(dataset_dir, 0, lambda a: a["node_pos"][:, -1].__iadd__(50.0), N_NODES)
    with pytest.raises(DataError, match="cable length"):
        load_dataset(dataset_dir)
    edit_episode(dataset_dir, 0, lambda a: a["node_pos"][:, -1].__isub__(50.0), N_NODES)
    edit_episode(dataset_dir, 0, lambda a: a["clamp_quat"].__imul__(2.0), N_NODES)
    with pytest.raises(DataError, match="unit quaternion"):
        load_dataset(dataset_dir)


def test_statistics_of_other_episodes_are_not_used(dataset_dir):
    # An interrupted resume can leave stats.json describing fewer episodes: it must not make
    # clean episodes fail, so the recorded range applies only when it covers them all.
    import json

    stats = json.loads((dataset_dir / STATS_PATH).read_text())
    stats["n_episodes"] -= 1
    stats["features"]["wrench"]["max"] = [0.0] * 6
    (dataset_dir / STATS_PATH).write_text(json.dumps(stats))
    assert len(load_dataset(dataset_dir)) == 6


def test_time_must_increase(dataset_dir):
    edit_episode(dataset_dir, 3, lambda a: a["time"].__setitem__(5, a["time"][4]), N_NODES)
    (dataset_dir / STATS_PATH).unlink()
    with pytest.raises(DataError, match="does not increase"):
        load_dataset(dataset_dir)


@pytest.mark.parametrize("n_frames", [0, 1])
def test_episodes_under_two_frames_are_refused(dataset_dir, n_frames):
    def cut(a):
        for k in list(a):
            a[k] = a[k][:n_frames]

    edit_episode(dataset_dir, 4, cut, N_NODES)
    recs = records(dataset_dir)
    recs[4]["n_frames"] = n_frames
    write_records(dataset_dir, recs)
    rerecord(dataset_dir, 4)
    with pytest.raises(DataError, match="at least 2"):
        load_dataset(dataset_dir)


def test_camera_nan_is_allowed_but_inf_is_not(tmp_path):
    from tests.data.conftest import tiny_config

    from cablefx.data.fake import FakeCameraEpisode
    from cablefx.data.generate import generate
    from cablefx.sim.camera import CameraConfig

    out = tmp_path / "cam"
    cam = CameraConfig(nodes=(1, 2, 3))
    generate(tiny_config(2), out, workers=1, progress=False,
             episode_fn=FakeCameraEpisode(), camera=cam)  # fmt: skip
    ds = load_dataset(out, features=["node_pos", "camera_pos"])
    assert np.isnan(ds.episodes[0]["camera_pos"]).any()  # documented: not detected

    def edit(a):
        a["camera_pos"][3, 0, 0] = np.inf

    rec = records(out)[0]
    from cablefx.data.format import decode_episode, encode_episode

    path = out / rec["file"]
    arrays = decode_episode(path, N_NODES, rec["n_frames"], n_points=3,
                            features=[*decode_episode(path, N_NODES).keys(), "camera_time",
                                      "camera_pos", "camera_true_pos"])  # fmt: skip
    edit(arrays)
    path.write_bytes(encode_episode(arrays, N_NODES, 0))
    rerecord(out, 0)
    with pytest.raises(DataError, match="non-finite"):
        load_dataset(out, features=["node_pos", "camera_pos"])


@pytest.mark.parametrize("key", ["index", "n_frames"])
def test_boolean_is_not_an_integer_in_the_episode_index(dataset_dir, key):
    recs = records(dataset_dir)
    recs[1][key] = True  # json true: Python's bool is an int, the format's is not
    write_records(dataset_dir, recs)
    with pytest.raises(DataError, match="valid episode index|invalid n_frames"):
        load_dataset(dataset_dir)
