"""Print ``name==version`` for the lower bound of each numeric and pure-Python dependency
declared in pyproject.toml, for the CI check on the oldest versions allowed.

The simulator stack (jax, jaxlib, mujoco, mujoco-mjx) is pinned and left as declared.
"""

import re
import sys
import tomllib
from pathlib import Path

CHECKED = (
    "numpy",
    "scipy",
    "pandas",
    "pyarrow",
    "networkx",
    "typer",
    "rich",
    "numba",
    "matplotlib",
)

project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
bounds = {}
for spec in project["project"]["dependencies"]:
    m = re.fullmatch(r"([A-Za-z0-9_.-]+)\s*>=\s*([0-9][0-9A-Za-z.]*)", spec.strip())
    if m:
        bounds[m.group(1).lower()] = m.group(2)
missing = [name for name in CHECKED if name not in bounds]
if missing:
    sys.exit(f"pyproject.toml declares no lower bound for {missing}")
print(" ".join(f"{name}=={bounds[name]}" for name in CHECKED))
