"""`kt.evaluate` writes what `kt eval` writes, for a policy that runs in Python."""

from __future__ import annotations

import json

import numpy as np
import pytest

import kt
from conftest import run_cli

EPISODES = 4
TASKS = ["open_drawer", "close_jar", "push_buttons"]


def _summary_tasks(path):
    return json.loads((path / "summary.json").read_text())["tasks"]


@pytest.fixture(scope="module")
def cli_random(kt_cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli_random")
    run_cli(kt_cli, "eval", "--policy", "random", "--task", ",".join(TASKS), "--episodes", str(EPISODES),
            "--seed", "3", "--out", str(out))
    return out


def test_a_python_random_policy_writes_the_cli_summary(cli_random, tmp_path):
    out = tmp_path / "python_random"
    summary = kt.evaluate(kt.RandomPolicy(), TASKS, EPISODES, 3, str(out), render_cameras=False, progress=False)
    assert summary["run"]["policy"] == "python:random"
    assert _summary_tasks(out) == _summary_tasks(cli_random)
    # Episode for episode, action for action.
    assert (out / "episodes.jsonl").read_text() == (cli_random / "episodes.jsonl").read_text()
    for name in ["summary.md", "summary.csv", "success.png", "run.json"]:
        assert (out / name).is_file()
    run = json.loads((out / "run.json").read_text())
    assert run["base_seed"] == 3 and run["git_commit"] == kt.git_commit()
    # Nothing was drawn, so no adapter is named.
    assert run["renderers"] == []


def test_evaluate_resumes_an_interrupted_run(tmp_path):
    out = tmp_path / "run"
    kt.evaluate("scripted", ["close_jar"], 4, 0, str(out), progress=False)
    full = (out / "episodes.jsonl").read_text()
    lines = full.splitlines(keepends=True)
    # An interrupted run: two episodes done, a third cut off mid-line.
    (out / "episodes.jsonl").write_text("".join(lines[:2]) + lines[2][:40])
    with pytest.raises(RuntimeError, match="resume"):
        kt.evaluate("scripted", ["close_jar"], 4, 0, str(out), progress=False)
    kt.evaluate("scripted", ["close_jar"], 4, 0, str(out), resume=True, progress=False)
    assert (out / "episodes.jsonl").read_text() == full


class Hover:
    """Moves to a fixed pose above the table; reads the goal at reset."""

    config = {"height": 1.1}

    def __init__(self):
        self.goals = []
        self.seen = []

    def reset(self, info):
        self.goals.append(info["descriptions"][0])

    def act(self, obs):
        self.seen.append(sorted(obs))
        return np.array([0.3, 0.0, self.config["height"], 0.0, 1.0, 0.0, 0.0, 1.0, 0.0])


def test_a_python_object_policy_sees_observations_and_goals(tmp_path):
    policy = Hover()
    summary = kt.evaluate(policy, "open_drawer", 2, 0, str(tmp_path / "hover"), image_size=32,
                          max_keyframes=2, progress=False)
    assert summary["tasks"][0]["successes"] == 0
    assert policy.goals == ["open the bottom drawer"] * 2
    assert len(policy.seen) == 4 and "front" in policy.seen[0] and "wrist" in policy.seen[0]
    run = json.loads((tmp_path / "hover" / "run.json").read_text())
    assert run["policy"] == "python:Hover" and run["config"] == {"height": 1.1}
    # The adapter that drew the images it saw, as demo files name it.
    assert len(run["renderers"]) == 1 and run["renderers"][0].endswith(")") and "(" in run["renderers"][0]
    records = [json.loads(l) for l in (tmp_path / "hover" / "episodes.jsonl").read_text().splitlines()]
    assert [r["failure"] for r in records] == ["step_limit", "step_limit"]


def test_a_policy_that_raises_or_answers_badly_fails_its_episode(tmp_path):
    def broken(obs):
        raise RuntimeError("model exploded")

    kt.evaluate(broken, "close_jar", 1, 0, str(tmp_path / "broken"), render_cameras=False, progress=False)
    r = json.loads((tmp_path / "broken" / "episodes.jsonl").read_text())
    assert r["failure"] == "policy_error" and "model exploded" in r["detail"]

    kt.evaluate(lambda obs: [0.0] * 5, "close_jar", 1, 0, str(tmp_path / "short"), render_cameras=False,
                progress=False)
    r = json.loads((tmp_path / "short" / "episodes.jsonl").read_text())
    assert r["failure"] == "policy_error" and "9 numbers" in r["detail"]


def test_evaluate_refuses_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="unknown policy"):
        kt.evaluate("oracle", "close_jar", 1, 0, str(tmp_path / "a"))
    with pytest.raises(ValueError, match="episodes"):
        kt.evaluate("scripted", "close_jar", 0, 0, str(tmp_path / "b"))
    with pytest.raises(ValueError, match="twice"):
        kt.evaluate("scripted", ["close_jar", "close_jar"], 1, 0, str(tmp_path / "c"))
    with pytest.raises(ValueError, match="no_such_task|unknown task"):
        kt.evaluate("scripted", "no_such_task", 1, 0, str(tmp_path / "d"))
    with pytest.raises(ValueError, match="variations"):
        kt.evaluate("scripted", "close_jar", 1, 0, str(tmp_path / "e"), variation="99")
    with pytest.raises(ValueError, match="one worker"):
        kt.evaluate(Hover(), "close_jar", 1, 0, str(tmp_path / "f"), jobs=2)
    with pytest.raises(ValueError, match="callable"):
        kt.evaluate(42, "close_jar", 1, 0, str(tmp_path / "g"))


class InterruptedAt:
    """The scripted oracle, through Python, that is interrupted (Ctrl-C) in its third episode."""

    def __init__(self, stop_in_episode=None):
        self.stop_in_episode = stop_in_episode
        self.episodes = 0

    def reset(self, info):
        self.episodes += 1
        self.keyframes = list(info["demo"])

    def act(self, obs):
        if self.episodes == self.stop_in_episode and obs["step"] == 1:
            raise KeyboardInterrupt
        return self.keyframes[obs["step"]]


def test_an_interrupt_stops_the_run_and_resume_finishes_it_as_an_unbroken_one(tmp_path):
    whole = tmp_path / "whole"
    kt.evaluate(InterruptedAt(), "stack_blocks", 5, 0, str(whole), render_cameras=False, progress=False)
    out = tmp_path / "interrupted"
    with pytest.raises(KeyboardInterrupt):
        kt.evaluate(InterruptedAt(3), "stack_blocks", 5, 0, str(out), render_cameras=False, progress=False)
    kept = (out / "episodes.jsonl").read_text().splitlines()
    # The two finished episodes are kept; the interrupted one is not recorded as a failure.
    assert len(kept) == 2 and all(json.loads(l)["success"] for l in kept)
    assert not (out / "summary.json").exists()
    summary = kt.evaluate(InterruptedAt(), "stack_blocks", 5, 0, str(out), resume=True, render_cameras=False,
                          progress=False)
    assert summary["tasks"][0]["successes"] == 5
    assert (out / "episodes.jsonl").read_text() == (whole / "episodes.jsonl").read_text()
