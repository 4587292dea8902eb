#!/usr/bin/env python3
"""Markdown tables comparing runs of the same protocol: test success per task from each run's
`transporter/summary.json`, and the held-out keyframes at the last validation step from each run's
`curves/TASK/curves.csv` (as `kt train --validation` writes them).

Usage: ablation_table.py LABEL=RUN_DIR [LABEL=RUN_DIR ...]

Every RUN_DIR holds `curves/TASK/curves.csv` and a summary over its tasks: `transporter/summary.json`,
or else `seven_tasks/summary.json` (as in results/keyframe_share). Tasks are those of the runs
given after the first (each task once, in order), or the first's alone; a run without a task
shows "-".
"""
import csv
import json
import sys
from pathlib import Path


def successes(run: Path) -> dict:
    path = run / "transporter" / "summary.json"
    if not path.is_file():
        path = run / "seven_tasks" / "summary.json"
    summary = json.loads(path.read_text())
    return {t["task"]: t for t in summary["tasks"]}


def last_validation(run: Path, task: str):
    path = run / "curves" / task / "curves.csv"
    if not path.is_file():
        return None
    rows = [r for r in csv.DictReader(path.open()) if r["val_loss"]]
    if not rows:
        return None
    best = min(rows, key=lambda r: float(r["val_loss"]))
    last = rows[-1]
    levels = sorted(k[len("val_level"):-len("_exact")] for k in last if k.startswith("val_level") and k.endswith("_exact"))
    pct = lambda key: f"{100 * float(last[key]):.0f}"
    return {
        "step": last["step"],
        "loss": f"{float(last['val_loss']):.1f}",
        "best": best["step"],
        "exact": " / ".join(pct(f"val_level{l}_exact") for l in levels),
        "near": " / ".join(pct(f"val_level{l}_near") for l in levels),
        "open": pct("val_open"),
        "collide": pct("val_collide"),
    }


def main(args):
    if not args or any("=" not in a for a in args):
        sys.exit(__doc__)
    runs = [(label, Path(d)) for label, d in (a.split("=", 1) for a in args)]
    tables = {label: successes(d) for label, d in runs}
    tasks = [t for t in dict.fromkeys(t for label, _ in runs[1:] for t in tables[label])] or list(tables[runs[0][0]])

    print("| task | " + " | ".join(f"{label}: successes / episodes" for label, _ in runs) + " |")
    print("|---|" + "---:|" * len(runs))
    for task in tasks:
        cells = []
        for label, _ in runs:
            t = tables[label].get(task)
            cells.append("-" if t is None else f"{t['successes']} / {t['episodes']} ({', '.join(f'{k} {v}' for k, v in sorted(t['failures'].items()))})")
        print(f"| {task} | " + " | ".join(cells) + " |")
    print()
    print("| task | run | held-out loss (lowest at step) | exact % per level | near % per level | open % | collide % |")
    print("|---|---|---|---|---|---:|---:|")
    for task in tasks:
        for label, d in runs:
            v = last_validation(d, task)
            if v is None:
                print(f"| {task} | {label} | - | - | - | - | - |")
                continue
            print(f"| {task} | {label} | {v['loss']} at step {v['step']} ({v['best']}) | {v['exact']} | {v['near']} | {v['open']} | {v['collide']} |")


if __name__ == "__main__":
    main(sys.argv[1:])
