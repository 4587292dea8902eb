"""The policy's first keyframe of each test episode against the replayed demo's first keyframe
on the same seed (the same scene): translation and rotation error, gripper and
ignore-collisions agreement. Later keyframes are not compared: the scenes differ after the
first action."""
import json, math, sys, collections

def records(path):
    out = {}
    with open(path) as f:
        for line in f:
            r = json.loads(line)
            out[(r["task"], r["seed"])] = r
    return out

def angle(q1, q2):
    d = abs(sum(a * b for a, b in zip(q1, q2)))
    return math.degrees(2 * math.acos(min(1.0, d)))

def half_turn(q):
    """q followed by a half turn about the tool's z axis (the approach axis): the same grasp for
    the two-finger gripper."""
    x, y, z, w = q
    # q * (0, 0, 1, 0) in (x, y, z, w)
    return (y, -x, w, -z)

def grasp_angle(q1, q2):
    return min(angle(q1, q2), angle(q1, half_turn(q2)))

def main(policy_path, replay_path, cell_cm):
    pol, rep = records(policy_path), records(replay_path)
    rows = collections.defaultdict(list)
    for key, p in sorted(pol.items()):
        r = rep.get(key)
        if r is None or not p["actions"] or not r["actions"]:
            continue
        a, b = p["actions"][0], r["actions"][0]
        t = math.dist(a["position"], b["position"]) * 100
        rows[key[0]].append((t, grasp_angle(a["quaternion_xyzw"], b["quaternion_xyzw"]),
                             a["gripper_open"] == b["gripper_open"], a["ignore_collisions"] == b["ignore_collisions"], p["success"]))
    print(f"| task | episodes | median translation error (cm) | within {cell_cm} cm | median rotation error, up to a half turn about the tool axis (deg) | within 15 deg | gripper agrees | ignore-collisions agrees |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for task, v in rows.items():
        n = len(v)
        ts = sorted(x[0] for x in v); rs = sorted(x[1] for x in v)
        med = lambda s: (s[(n - 1) // 2] + s[n // 2]) / 2
        print(f"| {task} | {n} | {med(ts):.1f} | {sum(x[0] <= cell_cm for x in v)} | {med(rs):.0f} | {sum(x[1] <= 15 for x in v)} | {sum(x[2] for x in v)} | {sum(x[3] for x in v)} |")

if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]) if len(sys.argv) > 3 else 2.1)
