"""Data sets on disk: a directory of atomically written parts plus a JSON manifest.

Layout of ``OUT/``::

    manifest.json            what produced the data (experiment, distributions, seed, physics,
                             backend, package versions), its status and row count
    parts/part-00000.parquet rows [0, part_size), [part_size, 2 part_size), ... (Parquet), or
    data.csv                 all rows, once a CSV data set is complete (parts are merged)

A part is written to a temporary file and renamed into place, so a killed run loses at most the
part in flight and rerunning the same command continues with the missing parts.  The *identity*
of a data set (everything that changes its rows) is stored in the manifest; a different command
onto an existing data set is refused unless forced.  Every part carries the identity it belongs
to (the SHA-256 of the identity and its row range, in its side file ``part-*.sha256`` and, for
Parquet, in the file's own metadata), so a part copied in from another data set, or from
another row range of this one, is never taken as one of this set's parts.  This module does
not import JAX, so the command-line tools that only read data start fast.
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
from mjxstack.lock import LOCK_NAME, DatasetLock
from stackfix.csvfile import read_csv
from stackfix.files import (
    atomic_write,
    atomic_write_bytes,
    atomic_write_text,
    file_sha256,
    unique_keys,
)

SCHEMA = "mjxstack.dataset/1"
FORMATS = ("parquet", "csv")


#: The key of a Parquet part's own metadata that names the data set and rows it belongs to.
PART_KEY = b"stackfix.part"


def write_frame(
    path: Path, frame: pd.DataFrame, fmt: str, part: dict[str, Any] | None = None
) -> None:
    """Write a frame as Parquet or CSV to ``path`` atomically.

    Parameters
    ----------
    path
        The file to write.
    frame
        The rows.
    fmt
        ``"parquet"`` or ``"csv"``.
    part
        For a Parquet part: the identity and row range it belongs to, stored in the file's
        metadata under :data:`PART_KEY`.
    """
    if fmt == "parquet":

        def write(tmp: str) -> None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(frame, preserve_index=False)
            if part is not None:
                meta = dict(table.schema.metadata or {})
                meta[PART_KEY] = json.dumps(part, sort_keys=True).encode()
                table = table.replace_schema_metadata(meta)
            pq.write_table(table, tmp)

        atomic_write(path, write)
    else:
        atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))


def _embedded_part(path: Path) -> dict[str, Any] | None:
    """The identity and row range a Parquet part names in its metadata (None: none)."""
    import pyarrow.parquet as pq

    meta = pq.ParquetFile(path).schema_arrow.metadata or {}
    raw = meta.get(PART_KEY)
    return None if raw is None else json.loads(raw)


def _write_error(path: Path, exc: OSError) -> DatasetError:
    """The one-line error of a failed write (a full disk, a read-only folder, ...)."""
    msg = (
        f"cannot write {str(path)!r}: {exc.strerror or exc}; the parts already written are "
        "kept: fix the cause (e.g. free disk space) and rerun the same command to continue"
    )
    return DatasetError(msg)


def identity_sha256(identity: dict[str, Any]) -> str:
    """SHA-256 of a data set identity's canonical JSON (what determines its rows).

    The JSON has sorted keys and no spaces, and values it cannot hold are written as their
    ``str``, so equal identities hash alike whatever the order of their keys.

    Parameters
    ----------
    identity : dict
        A JSON-able description of everything that determines a data set's rows (as a
        :class:`DatasetWriter` is given).

    Returns
    -------
    str
        64 lowercase hexadecimal digits.

    Examples
    --------
    >>> digest = identity_sha256({"experiment": "e1", "n": 1000, "seed": 0})
    >>> len(digest), digest == identity_sha256({"seed": 0, "n": 1000, "experiment": "e1"})
    (64, True)
    >>> digest == identity_sha256({"experiment": "e1", "n": 1000, "seed": 1})
    False
    """
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def package_versions() -> dict[str, str]:
    """The installed versions of the packages a data set's rows depend on.

    Recorded in every manifest (its ``"packages"``), so a data set says which stackfix,
    MuJoCo, MJX, JAX, numpy, pandas and pyarrow made it.

    Returns
    -------
    dict of str to str
        Distribution name -> version, ``"not installed"`` for one that is missing.

    Examples
    --------
    >>> versions = package_versions()
    >>> sorted(versions)
    ['jax', 'jaxlib', 'mujoco', 'mujoco-mjx', 'numpy', 'pandas', 'pyarrow', 'stackfix']
    >>> import numpy
    >>> versions["numpy"] == numpy.__version__
    True
    """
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

    Parameters
    ----------
    out : path-like
        The data set directory.
    identity : dict
        JSON-able description of everything that determines the rows; it holds at least
        ``"format"`` (``"parquet"`` or ``"csv"``), ``"n"`` (rows) and ``"part_size"``.
    force : bool
        Replace an existing data set of a different command.
    lock : bool
        Take the data set's write lock (:class:`mjxstack.lock.DatasetLock`); False for a
        worker process of a run that holds it already.
    """

    def __init__(
        self, out: Path, identity: dict[str, Any], *, force: bool = False, lock: bool = True
    ) -> None:
        self.out = Path(out)
        self.identity = json.loads(json.dumps(identity))
        self.fmt = identity["format"]
        self.n = int(identity["n"])
        self.part_size = int(identity["part_size"])
        if self.fmt not in FORMATS:
            msg = f"format={self.fmt!r}: expected one of {list(FORMATS)}"
            raise DatasetError(msg)
        self.manifest_path = self.out / "manifest.json"
        self.identity_hash = identity_sha256(self.identity)
        self.lock = DatasetLock(self.out)
        try:
            self._prepare(force, lock)
        except BaseException:
            self.lock.release()
            raise

    def close(self) -> None:
        """Release the write lock (the run that opened the writer is done with it)."""
        self.lock.release()

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- set-up -------------------------------------------------------------------------------
    def _prepare(self, force: bool, lock: bool) -> None:
        if self.out.is_symlink() or (self.out.exists() and not self.out.is_dir()):
            msg = f"output {str(self.out)!r} exists and is not a directory"
            raise DatasetError(msg)
        for name in ("parts", "data.csv", "manifest.json", LOCK_NAME):
            if (self.out / name).is_symlink():
                msg = (
                    f"{str(self.out / name)!r} is a symbolic link; a data set never writes "
                    "through links (remove it, or use another --out)"
                )
                raise DatasetError(msg)
        wrong = _wrong_kinds(self.out)
        if wrong and not force:
            msg = (
                f"{str(self.out / wrong[0][0])!r} is {wrong[0][1]}; the data set is damaged: "
                "remove it and rerun the same command, or use --force to replace the data set"
            )
            raise DatasetError(msg)
        own = {"manifest.json", LOCK_NAME, "mujoco.log"}
        if (
            not self.manifest_path.exists()
            and self.out.exists()
            and any(p.name not in own for p in self.out.iterdir())
            and not force
        ):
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
        if lock:
            self.lock.acquire()  # from here on no other run writes this directory
        if wrong:  # forced: the data set is replaced
            self._clear()
        if self.manifest_path.exists():
            old = _identity_or_none(self.out)
            if old != self.identity:
                if not force:
                    if old is None:
                        msg = (
                            f"{str(self.manifest_path)!r} is damaged (no identity); use "
                            "--force to replace the data set"
                        )
                        raise DatasetError(msg)
                    diff = sorted(
                        k
                        for k in set(old) | set(self.identity)
                        if old.get(k) != self.identity.get(k)
                    )
                    msg = (
                        f"{str(self.out)!r} holds a data set of a different command "
                        f"(differs in {', '.join(diff)}); use another --out or --force to "
                        "replace it"
                    )
                    raise DatasetError(msg)
                self._clear()
        elif force and self.out.exists():
            self._clear()
        if not self.manifest_path.exists():
            self._write_manifest({"status": "running", "rows": 0, "created": _now()})

    def _clear(self) -> None:
        for name in ("parts", "data.csv", "manifest.json"):
            path = self.out / name
            try:
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path)
                else:
                    path.unlink(missing_ok=True)
            except OSError as exc:
                msg = f"cannot remove {str(path)!r} to replace the data set: {exc.strerror or exc}"
                raise DatasetError(msg) from None

    def _write_manifest(self, fields: dict[str, Any]) -> None:
        body = {
            "schema": SCHEMA,
            "identity": self.identity,
            "packages": package_versions(),
            **fields,
        }
        try:
            atomic_write_bytes(self.manifest_path, (json.dumps(body, indent=2) + "\n").encode())
        except OSError as exc:
            raise _write_error(self.manifest_path, exc) from None

    # -- parts --------------------------------------------------------------------------------
    @property
    def complete(self) -> bool:
        return read_manifest(self.out).get("status") == "complete"

    def part_range(self, p: int) -> tuple[int, int]:
        return p * self.part_size, min(self.n, (p + 1) * self.part_size)

    def part_path(self, p: int) -> Path:
        return self.out / "parts" / f"part-{p:05d}.{self.fmt}"

    def _sidecar(self, p: int) -> Path:
        return self.part_path(p).with_name(self.part_path(p).name + ".sha256")

    def part_tag(self, p: int) -> dict[str, Any]:
        """What part ``p`` carries to say where it belongs: this data set's identity hash and
        the part's row range."""
        start, stop = self.part_range(p)
        return {"identity_sha256": self.identity_hash, "start": start, "stop": stop}

    def part_record(self, p: int) -> dict[str, Any] | None:
        """Part ``p``'s record (file, row range, SHA-256) if the part on disk is intact.

        A part is intact when its side file names this data set's identity and this part's
        row range and records the checksum of the part's bytes. A Parquet part without a side
        file (its run was killed between the two writes) is taken when its own metadata names
        this identity and row range and its row count is right, and gets its record now; any
        other part is simulated again.
        """
        path = self.part_path(p)
        start, stop = self.part_range(p)
        if path.is_symlink() or not path.is_file():
            return None
        tag = self.part_tag(p)
        try:
            digest = file_sha256(path)
            side = self._sidecar(p)
            if side.is_file() and not side.is_symlink():
                rec = json.loads(side.read_text())
                if rec != {**tag, "sha256": digest}:
                    return None
            elif self.fmt != "parquet":
                return None
            elif _embedded_part(path) != tag or _count_rows(path, self.fmt) != stop - start:
                return None
        except Exception:  # an unreadable or damaged part is simply redone
            return None
        return {"file": path.name, "start": start, "stop": stop, "sha256": digest}

    def has_part(self, p: int) -> bool:
        """Whether part ``p`` is on disk and intact (see :meth:`part_record`)."""
        return self.part_record(p) is not None

    def missing_parts(self) -> list[int]:
        """Parts to simulate: the missing and damaged ones, and those of another data set or
        another row range.

        A complete data set is verified against its manifest first; if any of its data was
        lost or damaged, the set is reopened and the parts behind the damage are listed (rows
        depend only on the command, so the repair equals the original). Part files beyond the
        set's parts are removed.
        """
        every = range(n_parts(self.n, self.part_size))
        damage: list[str] = []
        if self.complete:
            damage = verify_dataset(self.out)
            if not damage:
                return []
        if self.fmt == "parquet" or not damage:
            self._remove_strays()
            todo = [p for p in every if not self.has_part(p)]
        else:  # the merged CSV file is damaged: its parts are gone
            todo = list(every)
        if damage:
            old = read_manifest(self.out)
            keep = {k: old[k] for k in ("created",) if k in old}
            self._write_manifest({"status": "repairing", "rows": 0, "damage": damage, **keep})
        return todo

    def _remove_strays(self) -> None:
        """Remove part files in ``parts/`` with an index beyond this data set's parts."""
        count = n_parts(self.n, self.part_size)
        for path in (self.out / "parts").glob(f"part-*.{self.fmt}*"):
            index = path.name.removeprefix("part-").split(".")[0]
            if not index.isdigit() or int(index) >= count:
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path)
                else:
                    path.unlink()

    def write_part(self, p: int, frame: pd.DataFrame) -> None:
        """Write part ``p`` atomically, then its side file with the checksum of its bytes."""
        start, stop = self.part_range(p)
        if len(frame) != stop - start:
            msg = f"part {p} has {len(frame)} rows, expected {stop - start}"
            raise DatasetError(msg)
        path = self.part_path(p)
        tag = self.part_tag(p)
        try:
            write_frame(path, frame, self.fmt, tag if self.fmt == "parquet" else None)
            record = {**tag, "sha256": file_sha256(path)}
            atomic_write_text(self._sidecar(p), json.dumps(record) + "\n")
        except OSError as exc:
            raise _write_error(path, exc) from None

    def finalize(self, **fields: Any) -> None:
        """Check every part, merge CSV parts, and mark the manifest complete with every
        part's (or the merged file's) checksum, which readers verify."""
        records = [self.part_record(p) for p in range(n_parts(self.n, self.part_size))]
        missing = [p for p, rec in enumerate(records) if rec is None]
        if missing:
            msg = f"cannot finalize {str(self.out)!r}: parts {missing} are missing or damaged"
            raise DatasetError(msg)
        frame = None
        sums: dict[str, Any] = {"parts": records}
        if self.fmt == "csv":
            frame = read_parts(self.out, "csv")
            try:
                write_frame(self.out / "data.csv", frame, "csv")
            except OSError as exc:
                raise _write_error(self.out / "data.csv", exc) from None
            sums = {"data_sha256": file_sha256(self.out / "data.csv")}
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
                **sums,
                **fields,
            }
        )


def verify_dataset(path: str | Path) -> list[str]:
    """What is lost or damaged in a complete data set directory (empty: nothing).

    Checked against the manifest: every part's (or the merged CSV's) SHA-256 and row range,
    no part missing and none extra. A complete manifest without its checksums is damaged:
    rerunning the command that made the set verifies each part by its side file, simulates
    the others again and records the checksums.
    """
    path = Path(path)
    manifest = read_manifest(path)
    identity = manifest["identity"]
    fmt = identity["format"]
    problems: list[str] = []
    if fmt == "csv":
        data = path / "data.csv"
        if data.is_symlink() or not data.is_file():
            return ["data.csv is missing" if not data.exists() else "data.csv is not a file"]
        if "data_sha256" not in manifest:
            return ["the manifest records no checksum of data.csv"]
        if file_sha256(data) != manifest["data_sha256"]:
            problems.append("data.csv differs from its recorded checksum")
        return problems
    parts = path / "parts"
    if parts.exists() and not parts.is_dir():
        return ["parts is not a directory"]
    on_disk = sorted(p.name for p in parts.glob("part-*.parquet")) if parts.is_dir() else []
    size, n = int(identity["part_size"]), int(identity["n"])
    expected = {
        f"part-{p:05d}.parquet": (p * size, min(n, (p + 1) * size)) for p in range(n_parts(n, size))
    }
    try:
        recorded = {rec["file"]: rec for rec in manifest["parts"]}
        ranges = {name: (rec["start"], rec["stop"]) for name, rec in recorded.items()}
    except (KeyError, TypeError):
        return ["the manifest records no (or malformed) part checksums"]
    if ranges != expected:
        for name in sorted(set(expected) - set(recorded)):
            problems.append(f"the manifest records no checksum of {name}")
        for name in sorted(set(recorded) & set(expected)):
            if ranges[name] != expected[name]:
                problems.append(f"the manifest records a wrong row range for {name}")
    for name in sorted(set(expected) - set(on_disk)):
        problems.append(f"{name} is missing")
    for name in sorted(set(on_disk) - set(expected)):
        problems.append(f"{name} is not part of the data set")
    for name in sorted(set(recorded) & set(on_disk) & set(expected)):
        file = parts / name
        if file.is_symlink() or file_sha256(file) != recorded[name].get("sha256"):
            problems.append(f"{name} differs from its recorded checksum")
    return problems


def _count_rows(path: Path, fmt: str) -> int:
    if fmt == "parquet":
        import pyarrow.parquet as pq

        return pq.ParquetFile(path).metadata.num_rows
    with open(path, "rb") as fh:
        return max(0, sum(1 for _ in fh) - 1)


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _wrong_kinds(out: Path) -> list[tuple[str, str]]:
    """The data set's own names that exist as the wrong kind of file: ``parts`` must be a
    directory, ``data.csv`` and ``manifest.json`` regular files."""
    wrong = []
    for name, want_dir in (("parts", True), ("data.csv", False), ("manifest.json", False)):
        path = out / name
        if not path.exists() or path.is_symlink():
            continue
        if want_dir and not path.is_dir():
            wrong.append((name, "not a directory"))
        elif not want_dir and not path.is_file():
            wrong.append((name, "a directory, not a file" if path.is_dir() else "not a file"))
    return wrong


def _identity_or_none(path: Path) -> dict[str, Any] | None:
    """The identity recorded in a data set's manifest; None when the manifest is damaged."""
    try:
        identity = read_manifest(path).get("identity")
    except DatasetError:
        return None
    return identity if isinstance(identity, dict) else None


def read_manifest(path: str | Path) -> dict[str, Any]:
    """The manifest of a data set directory.

    Parameters
    ----------
    path : str or path-like
        A data set directory (one with a ``manifest.json``).

    Returns
    -------
    dict
        The manifest: ``"schema"``, ``"identity"`` (what determines the rows),
        ``"packages"`` (:func:`package_versions`), ``"status"`` (``"running"``,
        ``"repairing"`` or ``"complete"``), ``"rows"``, and once complete ``"columns"``, the
        checksums of the parts (or of the merged CSV) and the run's statistics.

    Raises
    ------
    DatasetError
        For a directory without a manifest, or a damaged or foreign one.

    Examples
    --------
    >>> import os, shutil, tempfile
    >>> import pandas as pd
    >>> from mjxstack import DatasetWriter
    >>> out = tempfile.mkdtemp() + "/demo"
    >>> identity = {"experiment": "demo", "n": 2, "part_size": 2, "format": "parquet"}
    >>> with DatasetWriter(out, identity) as writer:
    ...     writer.write_part(0, pd.DataFrame({"onTop_1": pd.array([1, 0], dtype="Int8")}))
    ...     writer.finalize()
    >>> manifest = read_manifest(out)
    >>> manifest["status"], manifest["rows"], manifest["columns"], manifest["identity"]["n"]
    ('complete', 2, ['onTop_1'], 2)
    >>> read_manifest(os.path.dirname(out))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mjxstack.errors.DatasetError: '...' is not a data set: no manifest.json
    >>> shutil.rmtree(os.path.dirname(out))
    """
    mpath = Path(path) / "manifest.json"
    try:
        body = json.loads(mpath.read_text(), object_pairs_hook=unique_keys)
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
    frame = read_csv(path, "data set file", DatasetError)
    for col in frame.columns:
        if col.startswith("onTop_"):
            frame[col] = frame[col].astype("Int8")
    return frame


def read_dataset(path: str | Path) -> pd.DataFrame:
    """Read a data set: a ``mjxstack.rollout`` directory, or one ``.csv``/``.csv.gz``/``.parquet``.

    Incomplete directories are refused (their rows are not all there yet), and a complete one
    is first verified against the checksums in its manifest.

    Parameters
    ----------
    path : str or path-like
        A data set directory (written by ``mjxstack.rollout``, :func:`mjxstack.resimulate`
        or a :class:`DatasetWriter`), or a single ``.csv``, ``.csv.gz`` or ``.parquet`` file.

    Returns
    -------
    pandas.DataFrame
        Every row, in order (the parts concatenated); ``onTop_i`` columns read from CSV are
        nullable ``Int8``.

    Raises
    ------
    DatasetError
        For a missing path, an incomplete or damaged data set, an unreadable file or an
        unknown suffix.

    Examples
    --------
    >>> import os, shutil, tempfile
    >>> import pandas as pd
    >>> from mjxstack import DatasetWriter
    >>> out = tempfile.mkdtemp() + "/demo"
    >>> identity = {"experiment": "demo", "n": 3, "part_size": 2, "format": "parquet"}
    >>> on_top = pd.array([1, 0, 1], dtype="Int8")
    >>> rows = pd.DataFrame({"sample": [0, 1, 2], "onTop_1": on_top})
    >>> with DatasetWriter(out, identity) as writer:
    ...     writer.write_part(0, rows[:2])
    ...     writer.write_part(1, rows[2:].reset_index(drop=True))
    ...     writer.finalize()
    >>> read_dataset(out)
       sample  onTop_1
    0       0        1
    1       1        0
    2       2        1
    >>> rows.to_csv(out + ".csv", index=False)
    >>> read_dataset(out + ".csv").dtypes["onTop_1"]
    Int8Dtype()
    >>> shutil.rmtree(os.path.dirname(out))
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
            damage = verify_dataset(path)
            if damage:
                msg = (
                    f"data set {str(path)!r} is damaged: {'; '.join(damage[:3])}"
                    f"{' ...' if len(damage) > 3 else ''}; rerun the command that made it to "
                    "repair it"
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
