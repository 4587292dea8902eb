"""Gymnasium environments: one per RLBench task, ``kt/<TaskName>-v0``.

An environment is one task's episode loop with RLBench's semantics (the arm moves to the
action's pose along a straight line if one is free, else a planned path; then the gripper acts;
then success is checked). Stepping, physics and rendering run in Rust with the interpreter
released.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _native

#: The four RLBench cameras, in observation order.
CAMERAS = ("front", "left_shoulder", "right_shoulder", "wrist")

#: Seeds a Gymnasium reset without a seed draws from (below 2**40, as the CLI's seeds).
_SEED_BOUND = 1 << 40


def env_id(task: str) -> str:
    """The registered id of a task, e.g. ``open_drawer`` -> ``kt/OpenDrawer-v0``."""
    return "kt/" + "".join(part.capitalize() for part in task.split("_")) + "-v0"


def observation_space(image_size: int, render_cameras: bool, max_steps: int, joints: int = 6) -> spaces.Dict:
    """The observation space of an environment rendering ``image_size`` square images."""
    h = w = image_size
    entries: dict[str, spaces.Space] = {}
    if render_cameras:
        for name in CAMERAS:
            entries[name] = spaces.Dict(
                {
                    "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
                    "depth": spaces.Box(0.0, np.inf, (h, w), np.float32),
                    "point_cloud": spaces.Box(-np.inf, np.inf, (h, w, 3), np.float32),
                    "intrinsics": spaces.Box(-np.inf, np.inf, (3, 3), np.float64),
                    "extrinsics": spaces.Box(-np.inf, np.inf, (4, 4), np.float64),
                }
            )
    entries["joint_positions"] = spaces.Box(-np.inf, np.inf, (joints,), np.float64)
    entries["gripper_pose"] = spaces.Box(-np.inf, np.inf, (7,), np.float64)
    entries["gripper_open"] = spaces.Box(0.0, 1.0, (1,), np.float64)
    entries["step"] = spaces.Discrete(max_steps + 1)
    return spaces.Dict(entries)


def action_space(workspace: dict[str, np.ndarray]) -> spaces.Box:
    """RLBench's action: position (inside the workspace box), quaternion xyzw, gripper open
    (> 0.5 opens), ignore_collisions (> 0.5)."""
    low = np.concatenate([workspace["min"], [-1.0, -1.0, -1.0, -1.0, 0.0, 0.0]])
    high = np.concatenate([workspace["max"], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]])
    return spaces.Box(low, high, (9,), np.float64)


class KtEnv(gymnasium.Env):
    """One RLBench task as a Gymnasium environment.

    ``reset(seed=s, options={"variation": v})`` builds the episode of variation ``v`` (default
    0) for seed ``s``: the same seed and variation give the same episode, here and in
    ``kt eval``. ``step(action)`` takes RLBench's 9 numbers; it also takes a scripted keyframe
    dict from ``info["demo"]`` (privileged: ``action`` plus the script's ``motion`` and exact
    ``gripper_open``), which is how the scripted oracle is driven from Python.

    The reward is 1 on the step that succeeds, else 0; ``terminated`` on success or failure
    (no plan, no IK, unstable physics); ``truncated`` after ``max_steps`` actions (25). An
    action that is malformed or outside the workspace raises :class:`kt.InvalidActionError`
    and leaves the episode unchanged (RLBench raises ``InvalidActionError`` there too).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        task: str,
        image_size: int = 128,
        render_cameras: bool = True,
        max_steps: int | None = None,
        ignore_collisions_skips_table: bool = False,
    ):
        self._env = _native.Env(
            task,
            image_size=image_size,
            render_cameras=render_cameras,
            max_steps=max_steps,
            ignore_collisions_skips_table=ignore_collisions_skips_table,
        )
        self.task = task
        self.variation_count = self._env.variation_count
        self.max_steps = self._env.max_steps
        self.observation_space = observation_space(image_size, render_cameras, self.max_steps)
        self.action_space = action_space(self._env.workspace)
        self._variation = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        variation = options.pop("variation", self._variation)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}: the only option is 'variation'")
        if isinstance(variation, bool) or not isinstance(variation, (int, np.integer)):
            raise ValueError(f"options['variation'] must be an integer, got {variation!r}")
        if not 0 <= variation < self.variation_count:
            raise ValueError(f"{self.task} has variations 0 to {self.variation_count - 1} (got {variation})")
        self._variation = int(variation)
        if seed is None:
            episode_seed = int(self.np_random.integers(0, _SEED_BOUND))
        else:
            if seed < 0:
                raise ValueError(f"seed must be non-negative, got {seed}")
            episode_seed = int(seed)
        return self._env.reset(episode_seed, self._variation)

    def step(self, action):
        if not isinstance(action, dict):
            try:
                action = np.asarray(action, dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise _native.InvalidActionError(f"an action is 9 numbers, got {action!r} ({e})") from None
            if action.shape != (9,):
                raise _native.InvalidActionError(
                    "an action is 9 numbers (x, y, z, qx, qy, qz, qw, gripper_open, ignore_collisions), "
                    f"got an array of shape {action.shape}"
                )
        return self._env.step(action)

    @property
    def description(self) -> str:
        return self._env.description

    @property
    def workspace(self) -> dict[str, np.ndarray]:
        """The box an action's position must lie in: ``{"min": xyz, "max": xyz}``."""
        return self._env.workspace


def register_all() -> list[str]:
    """Registers ``kt/<TaskName>-v0`` for every task; returns the ids."""
    ids = []
    for name, _variations, _description in _native.task_list():
        i = env_id(name)
        if i not in gymnasium.registry:
            gymnasium.register(id=i, entry_point="kt.envs:KtEnv", kwargs={"task": name}, max_episode_steps=None)
        ids.append(i)
    return ids
