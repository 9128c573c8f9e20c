"""stackfix.files: atomic writes with any legal file name, permissions kept; stackfix.csvfile."""

import os

import pytest

from stackfix.csvfile import read_csv
from stackfix.files import atomic_write, atomic_write_text


class Refused(Exception):
    pass


def test_a_name_of_255_characters_is_written(tmp_path):
    name = "m" * 250 + ".json"  # the longest legal name: the temporary name must fit too
    atomic_write_text(tmp_path / name, "{}")
    assert (tmp_path / name).read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_file_written_over_keeps_its_permissions(tmp_path):
    path = tmp_path / "model.json"
    atomic_write_text(path, "one")
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
    path.chmod(0o600)
    atomic_write_text(path, "two")
    assert path.read_text() == "two" and path.stat().st_mode & 0o777 == 0o600


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "t.txt"
    atomic_write_text(path, "old")

    def half(tmp):
        with open(tmp, "w") as fh:
            fh.write("ne")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write(path, half)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["t.txt"]


@pytest.mark.parametrize(
    "body, words",
    [
        ("a,b\n1,2,3\n", "Expected 2 columns, got 3"),
        ("a,b\n1,2\n3\n", "Expected 2 columns, got 1"),
        ("a,b,a\n1,2,3\n", "['a'] appear more than once"),
        ("a,,c\n1,2,3\n", "column 2 of the header has no name"),
        ("", "is empty"),
    ],
)
def test_malformed_csv_tables_are_refused(tmp_path, body, words):
    (tmp_path / "t.csv").write_text(body)
    with pytest.raises(Refused, match=words.replace("[", r"\[").replace("]", r"\]")):
        read_csv(tmp_path / "t.csv", "table", Refused)


def test_a_well_formed_csv_reads_as_pandas_would(tmp_path):
    import gzip

    import pandas as pd

    text = "x,label,n\n0.5,yes,1\n-1.25,no,2\n"
    (tmp_path / "t.csv").write_text(text)
    with gzip.open(tmp_path / "t.csv.gz", "wt") as fh:
        fh.write(text)
    for f in ("t.csv", "t.csv.gz"):
        frame = read_csv(tmp_path / f, "table", Refused)
        expected = pd.read_csv(tmp_path / "t.csv")
        pd.testing.assert_frame_equal(frame, expected, check_dtype=False)
    with pytest.raises(Refused, match="does not exist"):
        read_csv(tmp_path / "none.csv", "table", Refused)
