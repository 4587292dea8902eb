"""Demos from Python: recorded as `kt demos` records them, read back as NumPy arrays."""

from __future__ import annotations

import numpy as np
import pytest

import kt
from conftest import run_cli

SIZE = 32


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("py_demos")
    report = kt.demos("open_drawer", 2, seed=5, out=str(out), image_size=SIZE, progress=False)
    return out, report


def test_demos_writes_what_the_cli_writes(recorded, kt_cli, tmp_path):
    out, report = recorded
    assert len(report["written"]) == 2 and not report["failed"] and not report["existing"]
    run_cli(kt_cli, "demos", "--task", "open_drawer", "--episodes", "2", "--seed", "5", "--size", str(SIZE),
            "--out", str(tmp_path))
    cli_files = sorted(p.name for p in (tmp_path / "open_drawer").glob("*.mcap"))
    py_files = sorted(p.name for p in (out / "open_drawer").glob("*.mcap"))
    assert cli_files == py_files
    for name in py_files:
        a = kt.read_demo(str(out / "open_drawer" / name))
        b = kt.read_demo(str(tmp_path / "open_drawer" / name))
        for key in ["joint_positions", "gripper_pose", "gripper_open", "keyframes", "actions"]:
            assert np.array_equal(a[key], b[key]), key
        assert np.array_equal(a["cameras"]["front"]["rgb"], b["cameras"]["front"]["rgb"])
    # A rerun keeps the files that exist.
    again = kt.demos("open_drawer", 2, seed=5, out=str(out), image_size=SIZE, progress=False)
    assert len(again["existing"]) == 2 and not again["written"]


def test_read_demo_gives_stacked_frames_keyframes_and_actions(recorded):
    out, report = recorded
    d = kt.read_demo(report["written"][0])
    n = d["joint_positions"].shape[0]
    assert n > 10 and d["joint_positions"].shape == (n, 6)
    assert set(d["cameras"]) == set(kt.CAMERAS)
    front = d["cameras"]["front"]
    assert front["rgb"].shape == (n, SIZE, SIZE, 3) and front["rgb"].dtype == np.uint8
    assert front["depth"].shape == (n, SIZE, SIZE) and front["point_cloud"].shape == (n, SIZE, SIZE, 3)
    assert front["extrinsics"].shape == (n, 4, 4) and front["intrinsics"].shape == (n, 3, 3)
    assert d["gripper_pose"].shape == (n, 7) and d["gripper_open"].shape == (n,)
    assert np.all(np.diff(d["time"]) > 0)
    k = d["keyframes"]
    assert len(k) >= 2 and np.all(np.diff(k) > 0) and k[0] > 0 and k[-1] == n - 1
    assert d["actions"].shape == (len(k), 9)
    # A keyframe's action is the tool pose recorded at that frame.
    assert np.allclose(d["actions"][:, :3], d["gripper_pose"][k, :3])
    assert d["metadata"]["task"] == "open_drawer" and d["metadata"]["split"] == "train"
    assert int(d["metadata"]["seed"]) == kt.episode_seed("train", 5, 0)
    assert d["metadata"]["descriptions"][0] == "open the bottom drawer"
    assert [a["name"] for a in d["scripted_actions"]][:1] and d["scripted_actions"][-1]["frame"] <= n - 1


def test_a_damaged_demo_file_is_refused_by_name(recorded, tmp_path):
    _, report = recorded
    data = open(report["written"][0], "rb").read()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="cut.mcap"):
        kt.read_demo(str(cut))
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match="flipped.mcap"):
        kt.read_demo(str(bad))
    with pytest.raises(ValueError, match="missing.mcap"):
        kt.read_demo(str(tmp_path / "missing.mcap"))


def test_demos_refuses_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="split"):
        kt.demos("open_drawer", 1, out=str(tmp_path), split="validation")
    with pytest.raises(ValueError, match="variations"):
        kt.demos("open_drawer", 1, out=str(tmp_path), variation="7")
    with pytest.raises(ValueError, match="at least 1"):
        kt.demos("open_drawer", 0, out=str(tmp_path))
