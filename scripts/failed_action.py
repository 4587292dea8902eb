"""For each test episode that ended because an action could not be executed (no IK, planner
failure), that action against the replayed demo's action of the same index on the same seed:
translation and rotation error, and both gripper states. The scenes agree up to that action
only as far as the earlier actions did, so this reads best where those were close to the
demo's (see first_action.py for the first one).

Usage: failed_action.py POLICY_episodes.jsonl REPLAY_episodes.jsonl"""
import json, math, sys


def records(path):
    with open(path) as f:
        return {(r["task"], r["seed"]): r for r in map(json.loads, f)}


def angle(q1, q2):
    d = abs(sum(a * b for a, b in zip(q1, q2)))
    return math.degrees(2 * math.acos(min(1.0, d)))


def main(policy_path, replay_path):
    policy, replay = records(policy_path), records(replay_path)
    print("| task | episode | failure | action | translation error (cm) | rotation error (deg) | gripper open, policy / demo | detail |")
    print("|---|---:|---|---:|---:|---:|---|---|")
    for key, r in sorted(policy.items(), key=lambda kv: (kv[0][0], kv[1]["index"])):
        if r["success"] or r["failure"] not in ("no_ik", "planner_failure"):
            continue
        demo = replay.get(key)
        i = len(r["actions"]) - 1
        if demo is None or i >= len(demo["actions"]):
            print(f"| {key[0]} | {r['index']} | {r['failure']} | {i + 1} | (the demo has no such action) | | | |")
            continue
        a, d = r["actions"][i], demo["actions"][i]
        detail = (r.get("detail") or "").split(";")[0].replace("|", "/")
        print(
            f"| {key[0]} | {r['index']} | {r['failure']} | {i + 1} | {100 * math.dist(a['position'], d['position']):.1f} | "
            f"{angle(a['quaternion_xyzw'], d['quaternion_xyzw']):.0f} | {bool(a['gripper_open'])} / {bool(d['gripper_open'])} | {detail} |"
        )


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
