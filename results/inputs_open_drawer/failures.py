"""Failure reasons of a transporter evaluation and the action the policy proposed last.

Usage: python3 failures.py RUN_DIR...   (each RUN_DIR holds transporter/**/episodes.jsonl)
For every failed episode: its length, the last action's position and the tool's z axis
(its approach direction) in the world frame, and that action's outcome.
"""
import glob
import json
import sys


def tool_z(q):
    x, y, z, w = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


for run in sys.argv[1:]:
    path = glob.glob(run + "/transporter/**/episodes.jsonl", recursive=True)[0]
    by_reason = {}
    for line in open(path):
        episode = json.loads(line)
        if episode["success"]:
            continue
        last = episode["actions"][-1]
        by_reason.setdefault(episode["failure"], []).append(
            (episode["seed"], len(episode["actions"]), last["position"], tool_z(last["quaternion_xyzw"]), last["outcome"])
        )
    print(f"== {run}")
    for reason, rows in sorted(by_reason.items()):
        print(f"  {reason}: {len(rows)} episodes")
        for seed, steps, p, z, outcome in rows:
            print(
                f"    seed {seed}, action {steps}: position [{p[0]:.3f} {p[1]:.3f} {p[2]:.3f}]"
                f" tool z [{z[0]:.2f} {z[1]:.2f} {z[2]:.2f}], {outcome}"
            )
