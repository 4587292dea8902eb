"""The warning when images would be drawn through wgpu's GL backend without being asked for."""

from __future__ import annotations

import os
import subprocess
import sys

# Each case runs in a fresh interpreter: the adapter is looked up once per process, and the
# Vulkan loader reads its driver list when it starts.
_PROBE = r"""
import os, sys, tempfile, warnings
import kt

what = sys.argv[1]
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    if what == "env":
        kt.KtEnv("open_drawer", image_size=16)
    elif what == "env_twice":
        kt.KtEnv("open_drawer", image_size=16)
        kt.KtEnv("close_jar", image_size=16)
    elif what == "env_without_cameras":
        kt.KtEnv("open_drawer", render_cameras=False)
    elif what == "demos":
        kt.demos("open_drawer", 1, out=tempfile.mkdtemp(), image_size=16, progress=False)
    elif what == "evaluate":
        def policy(observation):
            raise RuntimeError("no action")
        try:
            kt.evaluate(policy, tasks=["open_drawer"], episodes=1, image_size=16, progress=False,
                        out=os.path.join(tempfile.mkdtemp(), "run"))
        except Exception:
            pass
    elif what == "evaluate_without_cameras":
        def policy(observation):
            raise RuntimeError("no action")
        try:
            kt.evaluate(policy, tasks=["open_drawer"], episodes=1, render_cameras=False, progress=False,
                        out=os.path.join(tempfile.mkdtemp(), "run"))
        except Exception:
            pass
    elif what == "evaluate_scripted":
        kt.evaluate("scripted", tasks=["open_drawer"], episodes=1, progress=False,
                    out=os.path.join(tempfile.mkdtemp(), "run"))
    else:
        raise SystemExit(f"unknown case {what}")
for w in caught:
    print(f"{w.category.__name__}: {w.message} @ {w.filename}")
"""

# No Vulkan driver to be found: wgpu falls back to GL (libegl1 and libgl1-mesa-dri, which
# setup.sh installs with the Vulkan driver).
NO_VULKAN = {"VK_ICD_FILENAMES": "/nonexistent/icd.json", "VK_DRIVER_FILES": "/nonexistent/icd.json"}
WARNING = "UserWarning: drawing through"


def _warnings_of(what: str, **env: str) -> list[str]:
    base = {k: v for k, v in os.environ.items() if k not in ("WGPU_BACKEND", "VK_ADD_DRIVER_FILES")}
    r = subprocess.run(
        [sys.executable, "-c", _PROBE, what], env={**base, **env}, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, f"{what}: {r.stdout}\n{r.stderr}"
    return [line for line in r.stdout.splitlines() if line.startswith(WARNING)]


def test_drawing_through_gl_unasked_warns_once_per_call_that_draws():
    assert _warnings_of("env") == [], "warned on this machine's Vulkan driver"
    for what in ("env", "demos", "evaluate"):
        found = _warnings_of(what, **NO_VULKAN)
        assert len(found) == 1, (what, found)
        assert "(Gl, " in found[0] and "WGPU_BACKEND=gl" in found[0] and "mesa-vulkan-drivers" in found[0], found
        # The warning names the caller's line, not the package's own code.
        assert found[0].endswith("@ <string>"), found
    # The adapter is looked up once per process, and every environment made still warns.
    assert len(_warnings_of("env_twice", **NO_VULKAN)) == 2


def test_no_warning_where_nothing_is_drawn_or_gl_was_asked_for():
    assert _warnings_of("env_without_cameras", **NO_VULKAN) == []
    assert _warnings_of("evaluate_without_cameras", **NO_VULKAN) == []
    assert _warnings_of("evaluate_scripted", **NO_VULKAN) == []
    assert _warnings_of("env", WGPU_BACKEND="gl", **NO_VULKAN) == []
