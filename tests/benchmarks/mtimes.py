"""Modification times of the files a driver run leaves, to show a rerun rewrites nothing."""

from mjxstack.lock import LOCK_NAME


def data_mtimes(root):
    """Every file below ``root`` but the data sets' locks (which record their last holder)."""
    return {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file() and p.name != LOCK_NAME}
