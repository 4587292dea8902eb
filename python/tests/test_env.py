"""The Gymnasium environments: conformance, determinism, spaces, and bad actions."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import kt

TABLE_TOP = 0.752


@pytest.mark.parametrize("env_id", kt.ENV_IDS)
def test_check_env_passes(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("render", [True, False])
def test_check_env_passes_without_cameras_and_small_images(render):
    env = gymnasium.make("kt/CloseJar-v0", image_size=32, render_cameras=render)
    check_env(env.unwrapped, skip_render_check=True)


def test_every_task_has_an_id():
    names = [t[0] for t in kt.TASKS]
    assert len(names) == len(kt.ENV_IDS) >= 7
    assert kt.env_id("open_drawer") == "kt/OpenDrawer-v0"
    assert kt.env_id("place_wine_at_rack_location") == "kt/PlaceWineAtRackLocation-v0"
    assert sorted(kt.ENV_IDS) == sorted(kt.env_id(n) for n in names)


def _equal(a, b, path=""):
    """Exact equality of nested observation / info structures."""
    assert type(a) is type(b), path
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _equal(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _equal(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        assert np.array_equal(a, b), path
    else:
        assert a == b, path


def _rollout(env, seed, actions):
    out = [env.reset(seed=seed)]
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            break
    return out


def test_same_seed_same_observations_and_rewards():
    env = gymnasium.make("kt/StackBlocks-v0", image_size=64)
    _, info = env.reset(seed=5)
    demo = info["demo"][:4]
    first = _rollout(env, 5, demo)
    second = _rollout(env, 5, demo)
    _equal(first, second)
    assert len(first) == 5
    # Another seed is another scene.
    other = env.reset(seed=7)
    assert not np.array_equal(other[0]["front"]["rgb"], first[0][0]["front"]["rgb"])
    assert other[1]["placement"] != first[0][1]["placement"]


def test_reset_without_seed_is_reproducible_from_the_first_seed():
    env = gymnasium.make("kt/OpenDrawer-v0", render_cameras=False)
    env.reset(seed=11)
    a = [env.reset()[1]["seed"] for _ in range(3)]
    env.reset(seed=11)
    b = [env.reset()[1]["seed"] for _ in range(3)]
    assert a == b and len(set(a)) == 3


def test_observations_have_the_declared_shapes_and_dtypes():
    size = 48
    env = gymnasium.make("kt/PushButtons-v0", image_size=size)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    for cam in kt.CAMERAS:
        c = obs[cam]
        assert c["rgb"].shape == (size, size, 3) and c["rgb"].dtype == np.uint8
        assert c["depth"].shape == (size, size) and c["depth"].dtype == np.float32
        assert c["point_cloud"].shape == (size, size, 3) and c["point_cloud"].dtype == np.float32
        assert c["intrinsics"].shape == (3, 3) and c["extrinsics"].shape == (4, 4)
        assert np.allclose(c["extrinsics"][3], [0, 0, 0, 1])
        assert np.allclose(c["extrinsics"][:3, :3] @ c["extrinsics"][:3, :3].T, np.eye(3), atol=1e-9)
    assert obs["joint_positions"].shape == (6,) and obs["gripper_pose"].shape == (7,)
    assert obs["gripper_open"].tolist() == [1.0] and obs["step"] == 0
    obs, *_ = env.step(info["demo"][0])
    assert env.observation_space.contains(obs) and obs["step"] == 1


def test_point_cloud_lies_on_the_table_and_matches_depth():
    env = gymnasium.make("kt/OpenDrawer-v0", image_size=64)
    obs, _ = env.reset(seed=1)
    front = obs["front"]
    # The front camera sees the table in its lower rows: a good share of its points lie on the
    # table top, which a transposed extrinsic or a wrong focal length would move off it.
    pts = front["point_cloud"].reshape(-1, 3)
    on_table = np.abs(pts[:, 2] - TABLE_TOP) < 0.005
    assert on_table.mean() > 0.2
    # Each point's distance along the camera's optical axis is the pixel's depth.
    cam_from_world = np.linalg.inv(front["extrinsics"])
    local = (cam_from_world[:3, :3] @ pts.T).T + cam_from_world[:3, 3]
    assert np.allclose(local[:, 2], front["depth"].reshape(-1), atol=1e-4)
    # And it projects back onto its own pixel.
    k = front["intrinsics"]
    u = k[0, 0] * local[:, 0] / local[:, 2] + k[0, 2] - 0.5
    v = k[1, 1] * local[:, 1] / local[:, 2] + k[1, 2] - 0.5
    vv, uu = np.mgrid[0:64, 0:64]
    assert np.allclose(u, uu.reshape(-1), atol=1e-2) and np.allclose(v, vv.reshape(-1), atol=1e-2)


def test_without_cameras_the_observation_has_only_robot_state():
    env = gymnasium.make("kt/CloseJar-v0", render_cameras=False)
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"joint_positions", "gripper_pose", "gripper_open", "step"}
    assert env.observation_space.contains(obs)


def _valid_action(info):
    return np.asarray(info["demo"][0]["action"])


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.zeros(8), "9 numbers"),
        (np.zeros(10), "9 numbers"),
        ([], "9 numbers"),
        ("not numbers", "9 numbers"),
        ([0.3, 0.0, 1.0, 0, 0, 0, 0, 1, 0], "no direction"),
        ([0.3, 0.0, np.nan, 0, 0, 0, 1, 1, 0], "(z) is NaN"),
        ([0.3, np.inf, 1.0, 0, 0, 0, 1, 1, 0], "(y) is inf"),
        ([5.0, 0.0, 1.0, 0, 0, 0, 1, 1, 0], "outside the workspace"),
        ([0.3, 0.0, 0.5, 0, 0, 0, 1, 1, 0], "outside the workspace"),
        ({"action": [0.3, 0, 1.0, 0, 0, 0, 1, 1, 0], "motion": "teleport"}, "motion"),
        ({"action": [0.3, 0, 1.0, 0, 0, 0, 1, 1, 0], "gripper_open": 2.0}, "gripper_open"),
        ({"motion": "linear"}, "action"),
    ],
)
def test_a_bad_action_raises_and_leaves_the_episode_usable(bad, words):
    env = gymnasium.make("kt/OpenDrawer-v0", render_cameras=False)
    obs, info = env.reset(seed=1)
    with pytest.raises(kt.InvalidActionError) as e:
        env.step(bad)
    assert words in str(e.value)
    assert isinstance(e.value, ValueError)
    # Nothing happened: the next valid action is the episode's first step.
    obs, reward, terminated, truncated, info = env.step(_valid_action(info))
    assert obs["step"] == 1 and info["step"] == 1 and info["outcome"] == "reached"


def test_step_before_reset_and_after_the_end_ask_for_reset():
    env = kt.KtEnv("open_drawer", render_cameras=False)
    with pytest.raises(kt.ResetNeeded):
        env.step(np.array([0.3, 0, 1.0, 0, 1, 0, 0, 1, 0]))
    _, info = env.reset(seed=1)
    for k in info["demo"]:
        *_, terminated, truncated, info = env.step(k)
        if terminated or truncated:
            break
    assert terminated and info["success"]
    with pytest.raises(kt.ResetNeeded):
        env.step(info["demo"][0]["action"] if "demo" in info else np.array([0.3, 0, 1.0, 0, 1, 0, 0, 1, 0]))
    env.reset(seed=1)


def test_truncation_after_the_step_limit():
    env = kt.KtEnv("close_jar", render_cameras=False, max_steps=3)
    _, info = env.reset(seed=1)
    hover = np.concatenate([info["demo"][0]["action"][:7], [1.0, 0.0]])
    results = [env.step(hover) for _ in range(3)]
    assert [r[3] for r in results] == [False, False, True]
    assert [r[2] for r in results] == [False, False, False]
    assert results[-1][4]["failure"] == "step_limit"


def test_variations_and_their_goals():
    env = gymnasium.make("kt/OpenDrawer-v0", render_cameras=False)
    goals = []
    for v in range(3):
        _, info = env.reset(seed=1, options={"variation": v})
        assert info["variation"] == v
        goals.append(info["descriptions"][0])
    assert goals == ["open the bottom drawer", "open the middle drawer", "open the top drawer"]
    with pytest.raises(ValueError, match="variations 0 to 2"):
        env.reset(seed=1, options={"variation": 3})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=1, options={"variaton": 1})
    with pytest.raises(ValueError):
        kt.KtEnv("no_such_task")
    with pytest.raises(ValueError, match="image_size"):
        kt.KtEnv("open_drawer", image_size=0)


def test_a_scripted_episode_reports_conditions_outcomes_and_poses():
    env = gymnasium.make("kt/SlideBlockToColorTarget-v0", render_cameras=False)
    _, info = env.reset(seed=2)
    assert info["outcome"] is None and info["failure"] is None and not info["success"]
    assert info["conditions"] and not any(info["conditions"].values())
    assert all(p.shape == (7,) for p in info["object_poses"].values())
    start = {k: v.copy() for k, v in info["object_poses"].items()}
    total = 0.0
    for k in info["demo"]:
        _, reward, terminated, truncated, info = env.step(k)
        total += reward
        assert info["outcome"] in ("reached", "stopped_at_success")
        if terminated or truncated:
            break
    assert total == 1.0 and info["success"] and all(info["conditions"].values())
    # The block moved: contacts pushed it, the poses say so.
    moved = [k for k in start if np.linalg.norm(start[k][:3] - info["object_poses"][k][:3]) > 0.02]
    assert moved
