"""Shared fixtures: the repository, the shipped scenes and the command-line binary."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


def shipped_scenes():
    """Every posture scene the project ships (motion scenes, with a ``duration_s``, excepted)."""
    out = []
    for folder in ["scenes", "ergonomics", "props"]:
        for p in sorted((ROOT / "assets" / folder).glob("*.json")):
            if '"duration_s"' not in p.read_text():
                out.append(p)
    return out


@pytest.fixture(scope="session")
def cli():
    """The ``mannequin`` binary: ``MANNEQUIN_BIN``, else the release or debug build."""
    env = os.environ.get("MANNEQUIN_BIN")
    candidates = [Path(env)] if env else []
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    candidates += [target / "release" / "mannequin", target / "debug" / "mannequin"]
    for c in candidates:
        if c.is_file():
            return c
    found = shutil.which("mannequin")
    if found:
        return Path(found)
    pytest.fail("no mannequin binary: build it (cargo build) or set MANNEQUIN_BIN")


def run_cli(cli, *args):
    out = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout
