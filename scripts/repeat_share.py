"""Per task and run: successes, the failures by kind, and how often the policy proposed the pose
it had just reached (the same position to within 1 mm and the same gripper state as the action
before): the episodes with such a repeat and the share of all actions that were one.

Usage: repeat_share.py LABEL=episodes.jsonl [LABEL=episodes.jsonl ...]"""
import collections, json, math, sys

def summarise(path):
    per_task = collections.OrderedDict()
    for line in open(path):
        r = json.loads(line)
        t = per_task.setdefault(r["task"], {"episodes": 0, "successes": 0, "failures": collections.Counter(),
                                           "repeating": 0, "repeats": 0, "actions": 0})
        a = r["actions"]
        repeats = sum(
            1
            for i in range(1, len(a))
            if math.dist(a[i]["position"], a[i - 1]["position"]) < 1e-3
            and a[i]["gripper_open"] == a[i - 1]["gripper_open"]
        )
        t["episodes"] += 1
        t["successes"] += bool(r["success"])
        if not r["success"]:
            t["failures"][r["failure"]] += 1
        t["repeating"] += repeats > 0
        t["repeats"] += repeats
        t["actions"] += len(a)
    return per_task

def main(args):
    print("| task | run | successes | failures | episodes repeating a pose | repeated actions |")
    print("|---|---|---:|---|---:|---:|")
    runs = [(a.split("=", 1)[0], summarise(a.split("=", 1)[1])) for a in args]
    tasks = list(collections.OrderedDict.fromkeys(t for _, s in runs for t in s))
    for task in tasks:
        for label, s in runs:
            if task not in s:
                continue
            t = s[task]
            failures = ", ".join(f"{k} {v}" for k, v in t["failures"].most_common()) or "none"
            share = 100.0 * t["repeats"] / max(1, t["actions"])
            print(f"| {task} | {label} | {t['successes']} of {t['episodes']} | {failures} | "
                  f"{t['repeating']} | {t['repeats']} of {t['actions']} ({share:.0f} %) |")

if __name__ == "__main__":
    main(sys.argv[1:])
