"""kt: RLBench's keyframe tasks, headless, as Gymnasium environments.

>>> import gymnasium, kt
>>> env = gymnasium.make("kt/OpenDrawer-v0", image_size=128)
>>> obs, info = env.reset(seed=1, options={"variation": 0})
>>> obs, reward, terminated, truncated, info = env.step(info["demo"][0])

Also: :func:`read_demo` (a demo file as NumPy arrays), :func:`demos` (record demos as
``kt demos`` does), :func:`evaluate` (a success table for any Python policy, as ``kt eval``
writes it).
"""

from __future__ import annotations

from . import _native
from ._native import (
    InvalidActionError,
    RandomPolicy,
    RenderError,
    ResetNeeded,
    SceneError,
    demos,
    episode_seed,
    evaluate,
    git_commit,
    read_demo,
)
from .envs import CAMERAS, KtEnv, env_id, register_all

#: Every task: (name, variation count, description).
TASKS = _native.task_list()

#: The registered Gymnasium ids, one per task.
ENV_IDS = register_all()

__all__ = [
    "CAMERAS",
    "ENV_IDS",
    "TASKS",
    "InvalidActionError",
    "KtEnv",
    "RandomPolicy",
    "RenderError",
    "ResetNeeded",
    "SceneError",
    "demos",
    "env_id",
    "episode_seed",
    "evaluate",
    "git_commit",
    "read_demo",
]
