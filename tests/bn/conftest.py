"""Make ``bn`` and the helper module ``bnref`` importable however pytest is started."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
for p in (_HERE.parents[1], _HERE):  # repo root (for ``import bn``), this folder
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))
