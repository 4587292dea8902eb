"""A random policy in a Gymnasium loop, then the same policy evaluated into a success table.

    python python/examples/random_policy.py [--task close_jar] [--episodes 5] [--out runs/random]

Runs in well under a minute on a laptop CPU (rendering with Mesa's software renderer).
"""

import argparse

import gymnasium
import numpy as np

import kt


class UniformRandom:
    """Uniform positions in the workspace, uniform rotations, random gripper and collision flags."""

    def __init__(self, workspace, seed=0):
        self.low, self.high = workspace["min"], workspace["max"]
        self.rng = np.random.default_rng(seed)
        self.config = {"seed": seed}

    def reset(self, info):
        # Seeded per episode, so a rerun of a seed draws the same actions.
        self.rng = np.random.default_rng([self.config["seed"], info["seed"]])

    def act(self, obs):
        q = self.rng.normal(size=4)
        q /= np.linalg.norm(q)
        flags = self.rng.integers(0, 2, size=2)
        return np.concatenate([self.rng.uniform(self.low, self.high), q, flags]).astype(np.float64)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="close_jar")
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--out", default="runs/random")
    args = p.parse_args()

    env = gymnasium.make(kt.env_id(args.task), image_size=128)
    policy = UniformRandom(env.unwrapped.workspace)
    obs, info = env.reset(seed=1)
    policy.reset(info)
    print(f"{args.task}: \"{info['descriptions'][0]}\"")
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        print(f"  step {info['step']}: {info['outcome']:<18} reward {reward}  failure {info['failure']}")
        if terminated or truncated:
            break

    # The same policy over test seeds, written as `kt eval` writes its tables.
    summary = kt.evaluate(policy, args.task, args.episodes, seed=0, out=args.out, resume=True)
    t = summary["tasks"][0]
    print(f"{t['task']}: {t['successes']}/{t['episodes']} successes; files in {summary['out']}")


if __name__ == "__main__":
    main()
