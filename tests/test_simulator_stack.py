"""The simulator stack is chosen by measurement: the pin in pyproject.toml, the choice written in
benchmarks/README.md (with the table behind it) and the installed versions must agree."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STACK = ("jax", "jaxlib", "mujoco", "mujoco-mjx")


def pins() -> dict[str, str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    out = {}
    for spec in project["project"]["dependencies"]:
        m = re.fullmatch(r"([A-Za-z0-9_.-]+)==([0-9][0-9A-Za-z.]*)", spec.strip())
        if m and m.group(1).lower() in STACK:
            out[m.group(1).lower()] = m.group(2)
    return out


def chosen_in_readme() -> dict[str, str]:
    text = (ROOT / "benchmarks" / "README.md").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("**Chosen:"))
    found = re.findall(r"([a-z-]+) ([0-9]+(?:\.[0-9]+)*)", line)
    return dict(found)


def test_the_pin_is_the_stack_the_benchmarks_chose():
    assert set(pins()) == set(STACK), "pyproject.toml must pin every part of the stack (==)"
    chosen = chosen_in_readme()
    assert {k: chosen.get(k) for k in STACK} == pins()


def test_the_installed_stack_is_the_pin():
    assert {name: metadata.version(name) for name in STACK} == pins()
