"""The scripted oracle driven from Python through `step` matches `kt eval` episode by episode."""

from __future__ import annotations

import json

import gymnasium
import numpy as np
import pytest

import kt
from conftest import run_cli

EPISODES = 10


def _python_oracle(task: str, seed: int) -> tuple[bool, int, str | None]:
    env = gymnasium.make(kt.env_id(task), render_cameras=False)
    _, info = env.reset(seed=seed, options={"variation": 0})
    steps, success = 0, False
    for keyframe in info["demo"]:
        _, reward, terminated, truncated, info = env.step(keyframe)
        steps += 1
        success = reward > 0
        if terminated or truncated:
            break
    return success, steps, info["failure"]


@pytest.fixture(scope="module")
def cli_records(kt_cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli_scripted")
    run_cli(kt_cli, "eval", "--policy", "scripted", "--episodes", str(EPISODES), "--out", str(out))
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("task", [t[0] for t in kt.TASKS])
def test_scripted_oracle_through_step_equals_the_cli(task, cli_records):
    records = [r for r in cli_records if r["task"] == task]
    assert len(records) == EPISODES
    python = []
    for i, r in enumerate(records):
        seed = kt.episode_seed("test", 0, i)
        assert r["seed"] == seed
        success, steps, failure = _python_oracle(task, seed)
        assert (success, steps) == (r["success"], r["keyframes"]), f"{task} episode {i} (seed {seed})"
        if not success:
            assert failure == r["failure"]
        python.append(success)
    assert sum(python) == sum(r["success"] for r in records)
    assert sum(python) >= EPISODES - 1


def _final_state(task: str, seed: int, keyframes):
    env = gymnasium.make(kt.env_id(task), render_cameras=False)
    env.reset(seed=seed)
    for k in keyframes:
        obs, _, terminated, truncated, info = env.step(k)
        if terminated or truncated:
            break
    return obs["joint_positions"], info["object_poses"]


@pytest.mark.parametrize("task", ["close_jar", "stack_blocks", "push_buttons"])
def test_a_scripted_keyframe_is_executed_with_its_motion_and_gripper_fraction(task):
    seed = kt.episode_seed("test", 0, 0)
    demo = gymnasium.make(kt.env_id(task), render_cameras=False).reset(seed=seed)[1]["demo"]
    assert {k["motion"] for k in demo} & {"planned", "linear"}
    q, poses = _final_state(task, seed, demo)
    # The same keyframes with RLBench's motion, and as plain 9-number actions, end elsewhere:
    # the dict's motion and exact gripper fraction are what `step` executed.
    for variant in (
        [dict(k, motion="linear_or_planned") for k in demo],
        [k["action"] for k in demo],
    ):
        q2, poses2 = _final_state(task, seed, variant)
        moved = not all(np.array_equal(poses[n], poses2[n]) for n in poses)
        assert moved or not np.array_equal(q, q2)



