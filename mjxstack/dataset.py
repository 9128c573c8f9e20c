"""Data sets on disk: a directory of atomically written parts plus a JSON manifest.

Layout of ``OUT/``::

    manifest.json            what produced the data (experiment, distributions, seed, physics,
                             backend, package versions), its status and row count
    parts/part-00000.parquet rows [0, part_size), [part_size, 2 part_size), ... (Parquet), or
    data.csv                 all rows, once a CSV data set is complete (parts are merged)

A part is written to a temporary file and renamed into place, so a killed run loses at most the
part in flight and rerunning the same command continues with the missing parts.  The *identity*
of a data set (everything that changes its rows) is stored in the manifest; a different command
onto an existing data set is refused unless forced.  This module does not import JAX, so the
command-line tools that only read data start fast.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from mjxstack.errors import DatasetError
from stackfix.files import atomic_write, atomic_write_bytes

SCHEMA = "mjxstack.dataset/1"
FORMATS = ("parquet", "csv")


def write_frame(path: Path, frame: pd.DataFrame, fmt: str) -> None:
    """Write a frame as Parquet or CSV to ``path`` atomically."""
    if fmt == "parquet":
        atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))
    else:
        atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))


def identity_sha256(identity: dict[str, Any]) -> str:
    """SHA-256 of a data set identity's canonical JSON (what determines its rows)."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def package_versions() -> dict[str, str]:
    out = {}
    for name in ("stackfix", "mujoco", "mujoco-mjx", "jax", "jaxlib", "numpy", "pandas", "pyarrow"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def n_parts(n: int, part_size: int) -> int:
    return -(-n // part_size)


class DatasetWriter:
    """Writes (or resumes) the data set of one command into ``out``.

    Args:
        out: the data set directory.
        identity: JSON-able description of everything that determines the rows.
        force: replace an existing data set of a different command.
    """

    def __init__(self, out: Path, identity: dict[str, Any], *, force: bool = False) -> None:
        self.out = Path(out)
        self.identity = json.loads(json.dumps(identity))
        self.fmt = identity["format"]
        self.n = int(identity["n"])
        self.part_size = int(identity["part_size"])
        if self.fmt not in FORMATS:
            msg = f"format={self.fmt!r}: expected one of {list(FORMATS)}"
            raise DatasetError(msg)
        self.manifest_path = self.out / "manifest.json"
        self._prepare(force)

    # -- set-up -------------------------------------------------------------------------------
    def _prepare(self, force: bool) -> None:
        if self.out.exists() and not self.out.is_dir():
            msg = f"output {str(self.out)!r} exists and is not a directory"
            raise DatasetError(msg)
        if self.manifest_path.exists():
            old = read_manifest(self.out)
            if old.get("identity") != self.identity:
                if not force:
                    diff = sorted(
                        k
                        for k in set(old.get("identity", {})) | set(self.identity)
                        if old.get("identity", {}).get(k) != self.identity.get(k)
                    )
                    msg = (
                        f"{str(self.out)!r} holds a data set of a different command "
                        f"(differs in {', '.join(diff)}); use another --out or --force to "
                        "replace it"
                    )
                    raise DatasetError(msg)
                self._clear()
        elif self.out.exists() and any(self.out.iterdir()) and not force:
            msg = (
                f"{str(self.out)!r} is a non-empty directory without a manifest; refusing to "
                "write into it (use another --out or --force)"
            )
            raise DatasetError(msg)
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            # a probe of its own: worker processes open the same directory at once
            fd, probe = tempfile.mkstemp(dir=self.out, prefix=".write-test-")
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            msg = f"cannot write to {str(self.out)!r}: {exc.strerror or exc}"
            raise DatasetError(msg) from None
        if (
            not self.manifest_path.exists()
            or read_manifest(self.out).get("identity") != self.identity
        ):
            self._write_manifest({"status": "running", "rows": 0, "created": _now()})

    def _clear(self) -> None:
        shutil.rmtree(self.out / "parts", ignore_errors=True)
        for name in ("data.csv", "manifest.json"):
            (self.out / name).unlink(missing_ok=True)

    def _write_manifest(self, fields: dict[str, Any]) -> None:
        body = {
            "schema": SCHEMA,
            "identity": self.identity,
            "packages": package_versions(),
            **fields,
        }
        atomic_write_bytes(self.manifest_path, (json.dumps(body, indent=2) + "\n").encode())

    # -- parts --------------------------------------------------------------------------------
    @property
    def complete(self) -> bool:
        return read_manifest(self.out).get("status") == "complete"

    def part_range(self, p: int) -> tuple[int, int]:
        return p * self.part_size, min(self.n, (p + 1) * self.part_size)

    def part_path(self, p: int) -> Path:
        return self.out / "parts" / f"part-{p:05d}.{self.fmt}"

    def has_part(self, p: int) -> bool:
        """Whether part ``p`` exists with the expected number of rows."""
        path = self.part_path(p)
        if not path.exists():
            return False
        start, stop = self.part_range(p)
        try:
            rows = _count_rows(path, self.fmt)
        except Exception:  # a damaged part is simply redone
            return False
        return rows == stop - start

    def missing_parts(self) -> list[int]:
        if self.complete:
            return []
        return [p for p in range(n_parts(self.n, self.part_size)) if not self.has_part(p)]

    def write_part(self, p: int, frame: pd.DataFrame) -> None:
        start, stop = self.part_range(p)
        if len(frame) != stop - start:
            msg = f"part {p} has {len(frame)} rows, expected {stop - start}"
            raise DatasetError(msg)
        write_frame(self.part_path(p), frame, self.fmt)

    def finalize(self, **fields: Any) -> None:
        """Check every part, merge CSV parts, and mark the manifest complete."""
        missing = [p for p in range(n_parts(self.n, self.part_size)) if not self.has_part(p)]
        if missing:
            msg = f"cannot finalize {str(self.out)!r}: parts {missing} are missing"
            raise DatasetError(msg)
        frame = None
        if self.fmt == "csv":
            frame = read_parts(self.out, "csv")
            write_frame(self.out / "data.csv", frame, "csv")
            shutil.rmtree(self.out / "parts", ignore_errors=True)
        old = read_manifest(self.out)
        columns = (
            list(frame.columns)
            if frame is not None
            else list(pd.read_parquet(self.part_path(0)).columns)
        )
        self._write_manifest(
            {
                "status": "complete",
                "rows": self.n,
                "columns": columns,
                "created": old.get("created", _now()),
                "finished": _now(),
                **fields,
            }
        )


def _count_rows(path: Path, fmt: str) -> int:
    if fmt == "parquet":
        import pyarrow.parquet as pq

        return pq.ParquetFile(path).metadata.num_rows
    with open(path, "rb") as fh:
        return max(0, sum(1 for _ in fh) - 1)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def read_manifest(path: str | Path) -> dict[str, Any]:
    """The manifest of a data set directory."""
    mpath = Path(path) / "manifest.json"
    try:
        body = json.loads(mpath.read_text())
    except FileNotFoundError:
        msg = f"{str(path)!r} is not a data set: no manifest.json"
        raise DatasetError(msg) from None
    except (OSError, ValueError) as exc:
        msg = f"damaged manifest {str(mpath)!r}: {exc}"
        raise DatasetError(msg) from None
    if not isinstance(body, dict) or body.get("schema") != SCHEMA:
        msg = f"{str(mpath)!r} is not a {SCHEMA} manifest"
        raise DatasetError(msg)
    return body


def read_parts(path: Path, fmt: str) -> pd.DataFrame:
    files = sorted((Path(path) / "parts").glob(f"part-*.{fmt}"))
    if not files:
        msg = f"{str(path)!r} holds no data parts"
        raise DatasetError(msg)
    reader = pd.read_parquet if fmt == "parquet" else _read_csv
    return pd.concat([reader(f) for f in files], ignore_index=True)


def _read_csv(path: Path) -> pd.DataFrame:
    frame = pd.read_csv(path)
    for col in frame.columns:
        if col.startswith("onTop_"):
            frame[col] = frame[col].astype("Int8")
    return frame


def read_dataset(path: str | Path) -> pd.DataFrame:
    """Read a data set: a ``mjxstack.rollout`` directory, or one ``.csv``/``.csv.gz``/``.parquet``.

    Incomplete directories are refused (their rows are not all there yet).
    """
    path = Path(path)
    if not path.exists():
        msg = f"data set {str(path)!r} does not exist"
        raise DatasetError(msg)
    try:
        if path.is_dir():
            manifest = read_manifest(path)
            if manifest.get("status") != "complete":
                msg = (
                    f"data set {str(path)!r} is incomplete ({manifest.get('status')}); rerun "
                    "the command that made it to finish it"
                )
                raise DatasetError(msg)
            fmt = manifest["identity"]["format"]
            if fmt == "csv":
                return _read_csv(path / "data.csv")
            return read_parts(path, "parquet")
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
        if path.name.endswith((".csv", ".csv.gz")):
            return _read_csv(path)
    except DatasetError:
        raise
    except Exception as exc:
        msg = f"cannot read data set {str(path)!r}: {exc}"
        raise DatasetError(msg) from None
    msg = f"data set {str(path)!r}: expected a directory, .csv, .csv.gz or .parquet"
    raise DatasetError(msg)
