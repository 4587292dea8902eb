#!/usr/bin/env python3
"""Replays one recorded episode's actions through the Gymnasium environment, on the same seed
and variation, and prints after each action its outcome, the tool position and one object's
position: to see what an object did in an episode that `episodes.jsonl` only summarises.

Usage: replay_actions.py EPISODES_JSONL INDEX OBJECT [TASK]

TASK picks the record when the file holds several tasks (default: the first record of INDEX).
Needs the `kt` Python package (`pip install ./python`).
"""
import json
import sys

import gymnasium
import kt  # noqa: F401  (registers the kt/ environments)


def env_id(task: str) -> str:
    return "kt/" + "".join(part.capitalize() for part in task.split("_")) + "-v0"


def main(args):
    if len(args) not in (3, 4):
        sys.exit(__doc__)
    path, index, name = args[0], int(args[1]), args[2]
    task = args[3] if len(args) == 4 else None
    with open(path) as f:
        records = [json.loads(line) for line in f if line.strip()]
    rec = next((r for r in records if r["index"] == index and task in (None, r["task"])), None)
    if rec is None:
        sys.exit(f"{path}: no episode {index}" + (f" of {task}" if task else ""))
    env = gymnasium.make(env_id(rec["task"]), render_cameras=False)
    _, info = env.reset(seed=rec["seed"], options={"variation": rec["variation"]})
    fmt = lambda v: "[" + ", ".join(f"{x:.3f}" for x in v[:3]) + "]"
    print(f"{rec['task']} episode {index}, seed {rec['seed']}: {name} at reset {fmt(info['object_poses'][name])}")
    print("action | recorded outcome | outcome now | tool | " + name)
    for k, a in enumerate(rec["actions"]):
        action = a["position"] + a["quaternion_xyzw"] + [a["gripper_open"], float(a["ignore_collisions"])]
        obs, _, terminated, truncated, info = env.step(action)
        detail = f" ({info['detail']})" if info.get("detail") else ""
        print(f"{k} | {a['outcome']} | {info['outcome']}{detail} | {fmt(obs['gripper_pose'])} | {fmt(info['object_poses'][name])}")
        if terminated or truncated:
            break


if __name__ == "__main__":
    main(sys.argv[1:])
