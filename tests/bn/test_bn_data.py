import gzip

import numpy as np
import pandas as pd
import pytest

import bn
from tests.bn.bnref import ref_data, ref_json, ref_path


def test_reference_csv_reads_codes_with_levels():
    data = ref_data("alarm")
    levels = ref_json("alarm.levels.json")
    assert data.n_rows == 20000 and data.n_cols == 37
    assert data.names == tuple(levels)
    for name, labs in levels.items():
        assert data.levels(name) == tuple(labs)
        col = data.column(name)
        assert col.min() >= 0 and col.max() < len(labs)
    frame = pd.read_csv(ref_path("alarm.codes.csv.gz"))
    np.testing.assert_array_equal(data.codes, frame.to_numpy())


def test_declared_unused_levels_are_kept():
    data = bn.DiscreteData(np.array([[0, 1], [1, 0]]), {"A": ["a", "b", "c"], "B": ["x", "y"]})
    assert data.n_levels("A") == 3
    assert list(data.cardinalities) == [3, 2]
    frame = data.to_frame()
    assert list(frame["A"].cat.categories) == ["a", "b", "c"]
    assert bn.ci_test(data, "A", "B").df == 2


def test_from_frame_categorical_integer_and_string_columns():
    frame = pd.DataFrame(
        {
            "cat": pd.Categorical(["lo", "hi", "lo"], categories=["lo", "mid", "hi"]),
            "int": [0, 1, 1],
            "str": ["b", "a", "b"],
        }
    )
    data = bn.DiscreteData.from_frame(frame, levels={"int": ["no", "yes"]})
    assert data.levels("cat") == ("lo", "mid", "hi")
    np.testing.assert_array_equal(data.column("cat"), [0, 2, 0])
    assert data.levels("int") == ("no", "yes")
    np.testing.assert_array_equal(data.column("int"), [0, 1, 1])
    assert data.levels("str") == ("a", "b")
    np.testing.assert_array_equal(data.column("str"), [1, 0, 1])
    np.testing.assert_array_equal(data.labels("str"), ["b", "a", "b"])


def test_read_csv_plain_and_gz_with_labels(tmp_path):
    text = "X,Y\nyes,1\nno,0\nyes,0\n"
    (tmp_path / "d.csv").write_text(text)
    with gzip.open(tmp_path / "d.csv.gz", "wt") as fh:
        fh.write(text)
    for f in ("d.csv", "d.csv.gz"):
        data = bn.read_csv(tmp_path / f, levels={"X": ["no", "yes", "maybe"]})
        assert data.levels("X") == ("no", "yes", "maybe")
        np.testing.assert_array_equal(data.column("X"), [1, 0, 1])
        assert data.levels("Y") == ("0", "1")


@pytest.mark.parametrize(
    ("codes", "levels", "match"),
    [
        (np.array([[0], [0]]), {"A": ["only"]}, r"column 'A' has 1 level\(s\)"),
        (np.array([[0.0], [np.nan]]), {"A": ["a", "b"]}, "column 'A' has 1 missing value"),
        (
            np.array([[0], [2]]),
            {"A": ["a", "b"]},
            r"code 2 at row 2 is outside its 2 levels \(expected 0 .. 1\)",
        ),
        (np.array([[0], [-1]]), {"A": ["a", "b"]}, "code -1 at row 2"),
        (np.array([[0.5], [1]]), {"A": ["a", "b"]}, "is not an integer"),
        (np.array([[0, 1]]), {"A": ["a", "b"]}, "2 columns but levels name 1"),
        (np.array([[0]]), {"A": ["a", "a"]}, "duplicate level labels"),
    ],
)
def test_bad_data(codes, levels, match):
    with pytest.raises(bn.DataError, match=match):
        bn.DiscreteData(codes, levels)


def test_bad_frames_and_files(tmp_path):
    with pytest.raises(bn.DataError, match="missing value"):
        bn.DiscreteData.from_frame(pd.DataFrame({"A": ["a", None, "b"]}))
    with pytest.raises(bn.DataError, match="value"):
        bn.DiscreteData.from_frame(pd.DataFrame({"A": ["a", "c"]}), levels={"A": ["a", "b"]})
    with pytest.raises(bn.DataError, match="1 level"):
        bn.DiscreteData.from_frame(pd.DataFrame({"A": ["a", "a"]}))
    with pytest.raises(bn.DataError, match="does not exist"):
        bn.read_csv(tmp_path / "nope.csv")
    (tmp_path / "bad.csv").write_text("A\n0\n5\n")
    with pytest.raises(bn.DataError, match=r"bad.csv.*code 5"):
        bn.read_csv(tmp_path / "bad.csv", levels={"A": ["a", "b"]}, codes=True)
    # a row with a field more than the header would shift the columns in pandas' reader
    (tmp_path / "shift.csv").write_text("A,B\na,b\nb,a,a\n")
    with pytest.raises(bn.DataError, match="Expected 2 columns, got 3"):
        bn.read_csv(tmp_path / "shift.csv")
    (tmp_path / "twice.csv").write_text("A,B,A\na,b,b\nb,a,a\n")
    with pytest.raises(bn.DataError, match=r"\['A'\] appear more than once"):
        bn.read_csv(tmp_path / "twice.csv")
    with pytest.raises(bn.DataError, match="unknown variable 'Q'"):
        ref_data("asia").column("Q")


def test_a_label_is_the_text_in_the_file(tmp_path):
    (tmp_path / "d.csv").write_text("A,B,C,D\n01,TRUE,1.50,NA\n1,True,1.5,None\n1,FALSE,2,x\n")
    data = bn.read_csv(tmp_path / "d.csv")
    assert data.levels("A") == ("01", "1")  # not one level 1
    assert data.levels("B") == ("FALSE", "TRUE", "True")
    assert data.levels("C") == ("1.5", "1.50", "2")
    assert data.levels("D") == ("NA", "None", "x")  # text, not missing values
    np.testing.assert_array_equal(data.labels("A"), ["01", "1", "1"])
    with_levels = bn.read_csv(tmp_path / "d.csv", levels={"A": ["1", "01"]})
    np.testing.assert_array_equal(with_levels.column("A"), [1, 0, 0])


@pytest.mark.parametrize(
    ("text", "kwargs", "match"),
    [
        ("A,B\na,b\n,a\nb,b\n", {}, r"'A' has 1 missing value\(s\) \(first at row 2\)"),
        ("A\n0\n1.0\n", {"levels": {"A": ["a", "b"]}, "codes": True}, "'1.0' at row 2 is not"),
        ("A\n0\n1\n", {"levels": {"A": ["a", "b"]}}, r"\['0', '1'\] are not among the levels"),
    ],
)
def test_missing_cells_and_codes_are_refused_with_their_row(tmp_path, text, kwargs, match):
    (tmp_path / "d.csv").write_text(text)
    with pytest.raises(bn.DataError, match=match):
        bn.read_csv(tmp_path / "d.csv", **kwargs)
