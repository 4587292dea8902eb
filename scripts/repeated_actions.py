"""Per failed episode of an `episodes.jsonl`: how many of its actions repeat the action before
(the same position to within 1 mm and the same gripper state), and the keyframe of the first
repeat. A policy stuck on the pose it has reached proposes it again until the keyframe limit."""
import json, math, sys

def main(path):
    print("| task | episode | failure | keyframes | repeated actions | first repeat at keyframe |")
    print("|---|---:|---|---:|---:|---:|")
    for line in open(path):
        r = json.loads(line)
        if r["success"]:
            continue
        a = r["actions"]
        repeats = [
            i + 1
            for i in range(1, len(a))
            if math.dist(a[i]["position"], a[i - 1]["position"]) < 1e-3
            and a[i]["gripper_open"] == a[i - 1]["gripper_open"]
        ]
        first = repeats[0] if repeats else "-"
        print(f"| {r['task']} | {r['index']} | {r['failure']} | {r['keyframes']} | {len(repeats)} | {first} |")

if __name__ == "__main__":
    main(sys.argv[1])
