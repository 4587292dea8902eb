"""Steps per second of the Gymnasium environments: the scripted oracle through ``step`` on the
test seeds ``kt eval`` runs, rendering off and on. ``kt bench env`` times the same episodes
through the Rust episode loop, so the two tables compare directly.

    python -m kt.bench [--episodes 10] [--size 128] [--task open_drawer,close_jar]
"""

from __future__ import annotations

import argparse
import time

import gymnasium

import kt


def step_rate(task: str, episodes: int, render: bool, size: int) -> tuple[int, float, int]:
    """(steps, seconds, successes) of the scripted oracle over the first test seeds."""
    env = gymnasium.make(kt.env_id(task), image_size=size, render_cameras=render)
    env.reset(seed=0)  # the renderer's start-up is not a step
    steps, successes = 0, 0
    start = time.perf_counter()
    for i in range(episodes):
        _, info = env.reset(seed=kt.episode_seed("test", 0, i))
        for keyframe in info["demo"]:
            _, reward, terminated, truncated, _ = env.step(keyframe)
            steps += 1
            if terminated or truncated:
                successes += reward > 0
                break
    return steps, time.perf_counter() - start, successes


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m kt.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--task", default=",".join(t[0] for t in kt.TASKS))
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    rows = []
    for render in (False, True):
        total_steps, total_seconds = 0, 0.0
        mode = "on" if render else "off"
        for task in args.task.split(","):
            steps, seconds, ok = step_rate(task, args.episodes, render, args.size)
            total_steps += steps
            total_seconds += seconds
            rows.append((f"{task} rendering {mode}", f"{steps / seconds:.1f} steps/s",
                         f"{steps} steps in {seconds:.2f} s, {ok}/{args.episodes} successes"))
        rows.append((f"all rendering {mode}", f"{total_steps / total_seconds:.1f} steps/s",
                     f"{total_steps} steps in {total_seconds:.2f} s, {args.size}x{args.size} images, Python"))
    w0 = max(9, *(len(r[0]) for r in rows))
    w1 = max(5, *(len(r[1]) for r in rows))
    print(f"{'benchmark':<{w0}}  {'value':>{w1}}  detail")
    print(f"{'-' * w0}  {'-' * w1}  ------")
    for name, value, detail in rows:
        print(f"{name:<{w0}}  {value:>{w1}}  {detail}")


if __name__ == "__main__":
    main()
