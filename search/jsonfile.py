"""Reading the JSON files of ``search`` (models and lookup tables) with one-line errors.

Standard library only: the lookup-table query path of ``stackfix`` goes through here.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def read_json(path: str | os.PathLike, what: str, error: type[Exception]) -> Any:
    """Parse ``path`` as JSON; a missing, unreadable or damaged file raises ``error`` with a
    message naming the file and the problem (``what`` names the kind of file)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        msg = f"{str(p)!r}: {what} does not exist"
        raise error(msg) from None
    except (OSError, UnicodeDecodeError) as exc:
        msg = f"{str(p)!r}: cannot read {what} ({exc})"
        raise error(msg) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        msg = f"{str(p)!r}: not valid JSON ({exc.msg} at line {exc.lineno}); damaged {what}?"
        raise error(msg) from None
