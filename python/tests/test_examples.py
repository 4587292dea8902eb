"""The examples run as the README says, and the interpreter is free while the world steps."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import kt
from conftest import ROOT


def _run_example(name: str, *args: str) -> str:
    r = subprocess.run([sys.executable, str(ROOT / "python" / "examples" / name), *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_the_scripted_example_solves_its_task():
    out = _run_example("scripted_policy.py", "--task", "close_jar", "--episodes", "3")
    assert "close_jar: 3/3 successes" in out


def test_the_random_example_writes_a_table(tmp_path):
    out = _run_example("random_policy.py", "--task", "open_drawer", "--episodes", "2", "--out", str(tmp_path / "r"))
    assert "open_drawer: " in out and (tmp_path / "r" / "summary.json").is_file()


def test_other_python_threads_run_while_the_world_steps():
    env = kt.KtEnv("stack_blocks", image_size=128)
    _, info = env.reset(seed=3)
    demo = info["demo"]
    inside_step = []  # (start, end) of every env.step call
    done = threading.Event()

    def stepping():
        for _ in range(3):
            env.reset(seed=3)
            for k in demo:
                t0 = time.perf_counter()
                *_, terminated, truncated, _ = env.step(k)
                inside_step.append((t0, time.perf_counter()))
                if terminated or truncated:
                    break
        done.set()

    # This thread counts, noting the time every 256 counts: alone, then beside the stepping.
    def count(until):
        n, marks = 0, []
        while not until():
            n += 1
            if n % 256 == 0:
                marks.append(time.perf_counter())
        return marks

    start = time.perf_counter()
    alone = count(lambda: time.perf_counter() - start > 0.3)
    rate = len(alone) / (alone[-1] - start)
    worker = threading.Thread(target=stepping)
    worker.start()
    marks = count(done.is_set)
    worker.join()
    stepped = sum(t1 - t0 for t0, t1 in inside_step)
    assert stepped > 0.2
    counted = sum(any(t0 < m < t1 for t0, t1 in inside_step) for m in marks)
    # Released, this thread keeps its pace inside the steps (measured on two cores: 1.8 times
    # the pace alone); held through physics and rendering, it fell to 0.37 of it.
    assert counted > 0.75 * rate * stepped, (counted, rate * stepped)
