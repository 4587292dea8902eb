"""The scripted oracle, driven from Python: a policy that reads the privileged info.

    python python/examples/scripted_policy.py [--task stack_blocks] [--episodes 10]

Each reset's info carries the task's scripted demonstration (``info["demo"]``: RLBench's 9
numbers per keyframe, plus the script's motion and exact gripper fraction) and every object's
pose. Stepping through the demo reproduces `kt eval --policy scripted` episode for episode.
Runs in a few seconds.
"""

import argparse

import gymnasium

import kt


class Scripted:
    """Replays the episode's scripted keyframes (privileged: for baselines and debugging)."""

    def reset(self, info):
        self.keyframes = list(info["demo"])

    def act(self, obs):
        return self.keyframes[obs["step"]]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="stack_blocks")
    p.add_argument("--episodes", type=int, default=10)
    args = p.parse_args()

    env = gymnasium.make(kt.env_id(args.task), render_cameras=False)
    policy = Scripted()
    successes = 0
    for i in range(args.episodes):
        seed = kt.episode_seed("test", 0, i)  # the seeds `kt eval` runs
        obs, info = env.reset(seed=seed, options={"variation": 0})
        policy.reset(info)
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            if terminated or truncated:
                break
        successes += reward > 0
        failed = [name for name, ok in info["conditions"].items() if not ok]
        print(f"episode {i} (seed {seed}): {'success' if reward > 0 else 'failure'} in {info['step']} steps"
              + (f", unmet: {failed}" if failed else ""))
    print(f"{args.task}: {successes}/{args.episodes} successes")


if __name__ == "__main__":
    main()
