"""The policy's proposals on test demos (`kt offline`'s offline.jsonl) against its actions in
the test episodes of the same seeds (`kt eval`'s episodes.jsonl), keyframe by keyframe: how
many proposals on the demo's observation equal the episode's action, their distances, and the
open / close choices on both sides. The first observation of an episode is the demo's own (same
seed, same scene); after that the episode's observations follow the policy's own actions.

usage: offline_vs_episodes.py OFFLINE_JSONL EPISODES_JSONL"""
import json, math, re, sys


def main(offline, episodes):
    episodes_by_seed = {}
    with open(episodes) as f:
        for line in f:
            r = json.loads(line)
            episodes_by_seed[r["seed"]] = r
    rows = []
    with open(offline) as f:
        for line in f:
            r = json.loads(line)
            m = re.search(r"seed_(\d+)", r["demo"])
            e = episodes_by_seed.get(int(m.group(1))) if m else None
            if e is None or r["keyframe"] >= len(e["actions"]):
                continue
            a = e["actions"][r["keyframe"]]
            rows.append((r, a, math.dist(a["position"], r["proposed_position"])))
    print("| keyframe | name | episodes | equal to the episode's action | median distance (cm) | open on the demo's observation | open in the episode |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for k in sorted({r["keyframe"] for r, _, _ in rows}):
        at = [(r, a, d) for r, a, d in rows if r["keyframe"] == k]
        same = sum(1 for r, a, d in at if d < 1e-4 and (a["gripper_open"] > 0.5) == r["proposed_open"])
        dists = sorted(d for _, _, d in at)
        n = len(dists)
        med = dists[n // 2] if n % 2 else (dists[n // 2 - 1] + dists[n // 2]) / 2
        demo_open = sum(1 for r, _, _ in at if r["proposed_open"])
        episode_open = sum(1 for _, a, _ in at if a["gripper_open"] > 0.5)
        print(f"| {k} | {at[0][0]['name']} | {n} | {same} | {med * 100:.1f} | {demo_open} | {episode_open} |")


if __name__ == "__main__":
    main(*sys.argv[1:3])
