"""Shared fixtures: the `kt` program of this source tree, for comparing against the CLI."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Rendering on machines without a display server needs a runtime directory.
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")


@pytest.fixture(scope="session")
def kt_cli() -> Path:
    """The release `kt` binary, built (or found up to date) from this tree."""
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "kt"], cwd=ROOT, check=True)
    path = ROOT / "target" / "release" / "kt"
    assert path.is_file(), f"{path} was not built"
    return path


def run_cli(kt_cli: Path, *args: str) -> subprocess.CompletedProcess:
    r = subprocess.run([str(kt_cli), *args], capture_output=True, text=True)
    assert r.returncode == 0, f"kt {' '.join(args)} failed:\n{r.stdout}\n{r.stderr}"
    return r
