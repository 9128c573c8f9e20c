"""The stackfix CLI: exit codes and text of every command, bad input, start-up cost."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import search
from search.cli import app
from search.paper.model import load_model
from search.paper.prevention import prevent
from tests.search.models import make_model, midpoint_values
from tests.search.synth import stack_frame

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
E1_ACTION = ["xOff_1=0.025", "yOff_1=0", "dropOff_1=0.01"]
TOWER = [
    "xOff_1",
    "yOff_1",
    "dropOff_1",
    "xOff_2",
    "yOff_2",
    "dropOff_2",
    "xOff_3",
    "yOff_3",
    "dropOff_3",
]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    stack_frame(20_000, 1, np.random.default_rng(1), n_nan=3).to_csv(d / "e1.csv", index=False)
    r = run("learn", d / "e1.csv", "--experiment", "e1", "--out", d / "m1.json")
    assert r.exit_code == 0, r.output
    r = run("table", "build", d / "m1.json", "--epsilon", "0.8", "--out", d / "t1.json")
    assert r.exit_code == 0, r.output
    tower = make_model(3, dict.fromkeys(TOWER, 3), seed=5, extra_arcs={"onTop_3": ("xOff_1",)})
    tower.save(d / "tower.json")
    return d


def assert_one_line_error(r, *words):
    """A domain error of the library: one ``error: ...`` line, exit code 2."""
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert "Traceback" not in r.output
    for w in words:
        assert w in lines[0], lines[0]


def assert_usage_error(r, option, *words):
    """A value typer refuses: one ``error:`` line naming the option and the ``--help`` to try
    (the same look as the library's errors), exit code 2."""
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1, r.output
    assert lines[0].startswith(f"error: Invalid value for '{option}'"), r.output
    assert "--help')" in lines[0], r.output
    for w in words:
        assert w in lines[0], r.output


def test_learn_reports_dropped_rows_and_arcs(files):
    r = run(
        "learn", files / "e1.csv", "--experiment", "e1", "--out", files / "again.json", "--json"
    )
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["dropped_rows"] == 3 and out["rows"] == 20_000 - 3
    assert out["dropped"] == {"outcomes": 3, "treatments": 0}
    assert ["xOff_1", "onTop_1"] in out["arcs"]
    assert load_model(files / "again.json").fingerprint == out["fingerprint"]


def test_predict_text_and_json(files):
    model = load_model(files / "m1.json")
    want = model.p(dict(a.split("=") for a in E1_ACTION))
    r = run("predict", files / "m1.json", *E1_ACTION)
    assert r.exit_code == 0, r.output
    assert f"P(onTop_1 = 1) = {want:.3f}" in r.output
    r = run("predict", files / "m1.json", *E1_ACTION, "--json")
    out = json.loads(r.stdout)
    assert out["p"] == want and set(out["input_intervals"]) == {"xOff_1", "yOff_1", "dropOff_1"}
    r = run(
        "predict",
        files / "m1.json",
        *E1_ACTION,
        "--method",
        "logic",
        "--samples",
        "50000",
        "--json",
    )
    out = json.loads(r.stdout)
    assert out["n_samples"] == 50_000 and abs(out["p"] - want) < 4 * out["standard_error"] + 0.02


def test_correct_json_matches_library_and_table(files):
    model = load_model(files / "m1.json")
    want = prevent(model, dict(a.split("=") for a in E1_ACTION)).to_json()
    r = run("correct", files / "m1.json", *E1_ACTION, "--json")
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)
    for key in (
        "input",
        "input_intervals",
        "p_current",
        "solution_intervals",
        "p_solution",
        "corrected",
        "explanation",
    ):
        assert got[key] == want[key], key
    assert "first cube" in got["explanation"] and "right" in got["explanation"]
    r = run("correct", files / "t1.json", *E1_ACTION, "--json")
    from_table = json.loads(r.stdout)
    assert from_table.pop("method") == "table"
    got.pop("method")
    assert from_table == got


def test_correct_human_table(files):
    r = run("correct", files / "m1.json", *E1_ACTION)
    assert r.exit_code == 0, r.output
    assert "solution interval" in r.output and "xOff_1*" in r.output
    assert "Explanation: The first cube was stacked too far to the right" in r.output


def test_correct_no_change_needed(files):
    r = run("correct", files / "m1.json", "xOff_1=0", "yOff_1=0", "dropOff_1=0.01", "--json")
    out = json.loads(r.stdout)
    assert out["solution_intervals"] is None and out["changed"] == []
    assert out["corrected"] == {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01}
    assert out["explanation"].startswith("No correction needed")


def test_history_aware_correction_of_a_tower(files):
    model = load_model(files / "tower.json")
    state = (2, 0, 0, 2, 0, 0, 2, 0, 0)
    vals = midpoint_values(model, state)
    args = [f"{n}={v!r}" for n, v in vals.items()]
    r = run(
        "correct",
        files / "tower.json",
        *args,
        "--fixed",
        "xOff_1,yOff_1,dropOff_1",
        "--evidence",
        "onTop_1=1",
        "--epsilon",
        "0.5",
        "--json",
    )
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    want = prevent(
        model, vals, epsilon=0.5, fixed=["xOff_1", "yOff_1", "dropOff_1"], evidence={"onTop_1": "1"}
    )
    assert out["corrected"] == want.corrected
    assert all(out["corrected"][n] == vals[n] for n in ("xOff_1", "yOff_1", "dropOff_1"))
    assert out["fixed"] == ["xOff_1", "yOff_1", "dropOff_1"] and out["evidence"] == {"onTop_1": "1"}


def test_corrected_csv_is_simulator_input(files):
    from mjxstack import read_params

    r = run("correct", files / "m1.json", *E1_ACTION, "--out", files / "one.csv")
    assert r.exit_code == 0, r.output
    params, sample = read_params(files / "one.csv")
    out = json.loads(run("correct", files / "m1.json", *E1_ACTION, "--json").stdout)
    assert params.shape == (1, 1, 3)
    assert params[0, 0].tolist() == [out["corrected"][n] for n in ("xOff_1", "yOff_1", "dropOff_1")]


def test_batch_correction(files):
    rng = np.random.default_rng(7)
    rows = [
        {
            "sample": 100 + i,
            "xOff_1": rng.uniform(-0.03, 0.03),
            "yOff_1": rng.uniform(-0.03, 0.03),
            "dropOff_1": rng.uniform(0.005, 0.1),
            "onTop_1": 0,
        }
        for i in range(40)
    ]
    with (files / "batch.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    r = run(
        "correct",
        files / "t1.json",
        "--input",
        files / "batch.csv",
        "--out",
        files / "fixed.csv",
        "--json",
    )
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert summary["rows"] == 40 and 0 < summary["corrected"] <= 40
    from mjxstack import read_params

    params, sample = read_params(files / "fixed.csv")
    assert sample.tolist() == [row["sample"] for row in rows]
    model = load_model(files / "m1.json")
    for k, row in enumerate(rows):
        c = prevent(model, {n: row[n] for n in ("xOff_1", "yOff_1", "dropOff_1")})
        assert params[k, 0].tolist() == pytest.approx(
            [c.corrected[n] for n in ("xOff_1", "yOff_1", "dropOff_1")], abs=0
        )


def test_explain(files):
    r = run("explain", files / "m1.json", *E1_ACTION)
    assert r.exit_code == 0, r.output
    assert r.output.startswith("The first cube was stacked too far to the right (+x): xOff_1 in")
    r = run("explain", files / "m1.json", "xOff_1=0", "yOff_1=-0.029", "dropOff_1=0.01", "--json")
    assert "-y" in json.loads(r.stdout)["explanation"]


def test_table_export(files):
    r = run("table", "export", files / "t1.json", "--format", "csv", "--out", files / "t1.csv")
    assert r.exit_code == 0, r.output
    with (files / "t1.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 75
    r = run(
        "table", "export", files / "t1.json", "--format", "json", "--out", files / "t1.rows.json"
    )
    assert len(json.loads((files / "t1.rows.json").read_text())["rows"]) == 75
    assert_usage_error(
        run("table", "export", files / "t1.json", "--format", "xml"),
        "--format",
        "'xml' is not one of",
    )


def test_table_for_another_model_is_refused(files):
    r = run(
        "correct", files / "tower.json", *[f"{n}=0.01" for n in TOWER], "--table", files / "t1.json"
    )
    assert_one_line_error(r, "built for model")
    r = run("correct", files / "t1.json", *E1_ACTION, "--epsilon", "0.9")
    assert_one_line_error(r, "other options", "epsilon 0.9 (table: 0.8)")


def test_show(files):
    r = run("show", files / "m1.json")
    assert r.exit_code == 0, r.output
    assert "onTop_1 <- " in r.output and "xOff_1" in r.output
    r = run("show", files / "m1.json", "--plot", files / "fig.png", "--json")
    assert r.exit_code == 0, r.output
    png = (files / "fig.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000  # DAG + three CPT panels
    info = json.loads(r.stdout)
    assert info["plot"] == str(files / "fig.png")
    assert info["parents"]["onTop_1"] and info["treatments"]["dropOff_1"]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["xOff_1=0.02", "yOff_1=0"], ["missing value", "dropOff_1"]),
        ([*E1_ACTION, "zOff_1=0"], ["unknown variable", "zOff_1"]),
        (["xOff_1=abc", "yOff_1=0", "dropOff_1=0.01"], ["not a number", "abc"]),
        (["xOff_1", "yOff_1=0", "dropOff_1=0.01"], ["NAME=VALUE"]),
        ([*E1_ACTION, "--fixed", "zOff_1"], ["unknown variable"]),
        ([*E1_ACTION, "--evidence", "onTop_1=1"], ["goal"]),
    ],
)
def test_bad_query_input(files, args, words):
    assert_one_line_error(run("correct", files / "m1.json", *args), *words)


@pytest.mark.parametrize(
    ("args", "option", "words"),
    [
        (["--epsilon", "0"], "--epsilon", ["not in the open interval (0, 1)"]),
        (["--epsilon", "1"], "--epsilon", ["not in the open interval (0, 1)"]),
        (["--epsilon", "1.5"], "--epsilon", ["not in the open interval (0, 1)"]),
        (["--epsilon", "nan"], "--epsilon", ["not in the open interval (0, 1)"]),
        (["--epsilon", "abc"], "--epsilon", ["unable to parse string as a number"]),
        (["--tie-break", "coin"], "--tie-break", ["'coin' is not one of 'first', 'best'"]),
        (
            ["--method", "logic", "--samples", "x"],
            "--samples",
            ["unable to parse string as an integer"],
        ),
        (["--method", "logic", "--samples", "0"], "--samples", ["greater than or equal to 1"]),
        (["--method", "magic"], "--method", ["'magic' is not one of 'exact', 'logic'"]),
    ],
)
def test_option_values_are_checked_by_typer(files, args, option, words):
    assert_usage_error(run("correct", files / "m1.json", *E1_ACTION, *args), option, *words)


def test_bad_files(files, tmp_path):
    assert_one_line_error(run("correct", tmp_path / "nope.json", *E1_ACTION), "does not exist")
    (tmp_path / "cut.json").write_text((files / "m1.json").read_text()[:200])
    assert_one_line_error(run("correct", tmp_path / "cut.json", *E1_ACTION), "not valid JSON")
    (tmp_path / "cut_t.json").write_text((files / "t1.json").read_text()[:-300])
    assert_one_line_error(run("predict", tmp_path / "cut_t.json", *E1_ACTION), "not valid JSON")
    (tmp_path / "other.json").write_text('{"format": "something"}')
    assert_one_line_error(
        run("predict", tmp_path / "other.json", *E1_ACTION), "neither a model nor a table"
    )
    assert_one_line_error(
        run("learn", tmp_path / "none.csv", "--out", tmp_path / "m.json"), "does not exist"
    )
    assert_usage_error(
        run("learn", files / "e1.csv", "--experiment", "e3", "--out", tmp_path / "m.json"),
        "--experiment",
        "'e3' is not one of 'e1', 'e2'",
    )
    assert_usage_error(
        run("learn", files / "e1.csv", "--alpha", "2", "--out", tmp_path / "m.json"),
        "--alpha",
        "(0, 1)",
    )
    assert_one_line_error(
        run("learn", files / "e1.csv", "--intervals", "xOff=one", "--out", tmp_path / "m.json"),
        "xOff=one",
    )
    assert_one_line_error(
        run("table", "build", files / "t1.json", "--out", tmp_path / "t.json"), "lookup table"
    )
    assert_usage_error(
        run("table", "build", files / "m1.json", "--epsilon", "-1", "--out", tmp_path / "t.json"),
        "--epsilon",
        "(0, 1)",
    )


def _subprocess(code: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=60,
        check=False,
    )


def test_cli_import_does_not_load_jax_or_mujoco():
    r = _subprocess(
        "import search.cli, sys; assert 'jax' not in sys.modules and 'mujoco' not in sys.modules"
    )
    assert r.returncode == 0, r.stderr


def test_console_entry_point_answers_like_the_app_and_stays_light(files):
    # The installed command runs search.cli's app; a table query loads neither JAX, MuJoCo nor
    # matplotlib (the command must start in a few tenths of a second).
    code = (
        "import sys, json\n"
        "sys.argv = ['stackfix', *sys.argv[1:]]\n"
        "from search.cli import app\n"
        "try:\n    app()\nexcept SystemExit as e:\n    code = e.code\n"
        "heavy = [m for m in ('jax', 'mujoco', 'matplotlib', 'scipy') if m in sys.modules]\n"
        "print(json.dumps({'code': code, 'heavy': heavy}), file=sys.stderr)\n"
    )
    r = _subprocess(code, "correct", str(files / "t1.json"), *E1_ACTION, "--json")
    info = json.loads(r.stderr.strip().splitlines()[-1])
    assert info == {"code": 0, "heavy": []}
    assert json.loads(r.stdout) == json.loads(
        run("correct", files / "t1.json", *E1_ACTION, "--json").stdout
    )
    r = _subprocess(
        code, "correct", str(files / "t1.json"), "xOff_1=abc", "yOff_1=0", "dropOff_1=0.01"
    )
    assert json.loads(r.stderr.strip().splitlines()[-1])["code"] == 2
    assert r.stderr.splitlines()[0] == (
        "error: xOff_1='abc' is not a number (metres, or with a unit: 20mm, 2cm)"
    )


def test_explain_success_says_it_cannot_explain(files):
    r = run("explain", files / "m1.json", "xOff_1=0", "yOff_1=0", "dropOff_1=0.01")
    assert r.exit_code == 0, r.output
    assert r.output.startswith("The model expected this action to succeed (P(onTop_1 = 1) = ")


def test_malformed_action_and_training_csvs_are_one_line_errors(files, tmp_path):
    shifted = tmp_path / "shifted.csv"  # pandas' reader would shift these columns silently
    shifted.write_text("xOff_1,yOff_1,dropOff_1\n0.01,0.0,0.02,0.03\n")
    twice = tmp_path / "twice.csv"
    twice.write_text("xOff_1,yOff_1,dropOff_1,yOff_1\n0.01,0.0,0.02,0.01\n")
    for bad, words in ((shifted, ["Expected 3 columns, got 4"]), (twice, ["more than once"])):
        out = tmp_path / "fixed.csv"
        r = run("correct", files / "t1.json", "--input", bad, "--out", out)
        assert_one_line_error(r, str(bad.name), *words)
        assert not out.exists()
        r = run("learn", bad, "--out", tmp_path / "m.json")
        assert_one_line_error(r, *words)


@pytest.mark.parametrize(
    "action, words",
    [
        (["xOff_1=0.005", "yOff_1=0", "dropOff_1=10"], ["dropOff_1='10'", "[0.005, 0.1]"]),
        (["xOff_1=3", "yOff_1=0", "dropOff_1=0.01"], ["xOff_1='3'", "[-0.03, 0.03]"]),
        (["xOff_1=-1e9", "yOff_1=0", "dropOff_1=0.01"], ["xOff_1='-1e9'"]),
        (["xOff_1=0", "yOff_1=0", "dropOff_1=-5"], ["dropOff_1='-5'", "--clip"]),
    ],
)
def test_values_outside_their_range_are_refused_unless_clipped(files, action, words):
    for command in ("predict", "correct", "explain"):
        for source in (files / "t1.json", files / "m1.json"):
            assert_one_line_error(run(command, source, *action), *words)
    r = run("correct", files / "t1.json", *action, "--clip", "--json")
    assert r.exit_code == 0, r.output
    given = json.loads(r.stdout)["input"]
    model = load_model(files / "m1.json")
    for name, (lo, hi) in zip(model.space.names, model.space.ranges, strict=True):
        assert lo <= given[name] <= hi
    # the Python API says the same
    values = dict(a.split("=") for a in action)
    with pytest.raises(search.InputError, match="outside its range"):
        search.LookupTable.load(files / "t1.json").lookup(values)
    assert search.LookupTable.load(files / "t1.json").lookup(values, clip=True).input == given


def test_values_beyond_the_training_draws_but_inside_the_range_are_answered(files):
    # training drew xOff_1 up to just below 0.03; 0.03 itself is in the range: the end interval
    model = load_model(files / "m1.json")
    i = model.space.position("xOff_1")
    assert model.space.edges[i][-1] < 0.03 == model.space.ranges[i][1]
    r = run("predict", files / "t1.json", "xOff_1=0.03", "yOff_1=-0.03", "dropOff_1=0.1")
    assert r.exit_code == 0, r.output


def test_a_batch_row_outside_the_range_is_an_error_naming_the_row(files, tmp_path):
    rows = "xOff_1,yOff_1,dropOff_1\n0.01,0,0.01\n0.0,0.0,10\n"
    (tmp_path / "a.csv").write_text(rows)
    out = tmp_path / "fixed.csv"
    r = run("correct", files / "t1.json", "--input", tmp_path / "a.csv", "--out", out)
    assert_one_line_error(r, "row 2", "dropOff_1=10.0", "[0.005, 0.1]")
    assert not out.exists()
    r = run("correct", files / "t1.json", "--input", tmp_path / "a.csv", "--out", out, "--clip")
    assert r.exit_code == 0, r.output
    assert pd.read_csv(out)["dropOff_1"].max() <= 0.1


@pytest.mark.parametrize(
    "evidence, words",
    [
        (["onTop_1=0", "onTop_2=1"], ["onTop_1=0 and onTop_2=1 is impossible"]),
        (["onTop_2=0"], ["rules out the goal onTop_3 = 1"]),
    ],
)
def test_evidence_of_probability_zero_is_an_error(files, evidence, words):
    model = load_model(files / "tower.json")
    state = (0,) * len(model.space.names)
    action = [f"{n}={v}" for n, v in midpoint_values(model, state).items()]
    args = [a for e in evidence for a in ("--evidence", e)]
    for command in ("predict", "correct"):
        assert_one_line_error(run(command, files / "tower.json", *action, *args), *words)
    with pytest.raises(search.InputError, match="fell stays fallen"):
        model.success_grid(dict(e.split("=") for e in evidence))


def test_learning_refuses_data_that_cannot_make_a_model(tmp_path):
    rng = np.random.default_rng(3)
    tower = stack_frame(2_000, 3, rng)
    tower.to_csv(tmp_path / "tower.csv", index=False)
    # a one-cube experiment on towers: refused, with the way out
    for kind in ("paper", "balance"):  # both kinds decide it alike
        args = ("--experiment", "e1", "--kind", kind, "--out", tmp_path / "m.json")
        r = run("learn", tmp_path / "tower.csv", *args)
        assert_one_line_error(r, "beyond the experiment's 1 cube(s)", "select cube 1's columns")
    assert not (tmp_path / "m.json").exists()
    one = stack_frame(2_000, 1, rng)
    # only successes: every prediction would be 1
    good = one[one["onTop_1"] == 1]
    good.to_csv(tmp_path / "good.csv", index=False)
    r = run("learn", tmp_path / "good.csv", "--experiment", "e1", "--out", tmp_path / "m.json")
    assert_one_line_error(r, f"all {len(good)} usable rows have onTop_1 = 1")
    # text where a number belongs: named, not dropped
    bad = one.astype({"xOff_1": object})
    bad.loc[7, "xOff_1"] = "abc"
    bad.to_csv(tmp_path / "abc.csv", index=False)
    r = run("learn", tmp_path / "abc.csv", "--experiment", "e1", "--out", tmp_path / "m.json")
    assert_one_line_error(r, "xOff_1 in row 8 is 'abc'")
    assert not (tmp_path / "m.json").exists()  # no refused learn wrote a model
    # a missing offset is dropped and said to be one
    gap = one.copy()
    gap.loc[[3, 4], "yOff_1"] = np.nan
    gap.to_csv(tmp_path / "gap.csv", index=False)
    r = run("learn", tmp_path / "gap.csv", "--experiment", "e1", "--out", tmp_path / "m.json")
    assert r.exit_code == 0, r.output
    assert "0 dropped for non-finite simulations (<NA> outcomes), 2 for missing offsets" in r.output
    assert load_model(tmp_path / "m.json").meta["n_rows"] == len(gap) - 2


def _iss(d, v):
    d["iss"] = v


def _edge(d, v):
    d["discretizer"]["variables"]["xOff_1"]["edges"][1] = v


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: _iss(d, "abc"), "iss='abc': expected a positive number"),
        (lambda d: _iss(d, -1), "iss=-1: expected a positive number"),
        (lambda d: _edge(d, "a"), "malformed discretizer description"),
    ],
)
def test_model_files_with_impossible_fields_are_one_line_errors(files, tmp_path, change, words):
    d = json.loads((files / "m1.json").read_text())
    change(d)
    (tmp_path / "bad.json").write_text(json.dumps(d))
    for command in ("predict", "show"):
        args = E1_ACTION if command == "predict" else []
        assert_one_line_error(run(command, tmp_path / "bad.json", *args), words)


def test_deeply_nested_json_is_a_one_line_error(tmp_path):
    (tmp_path / "deep.json").write_text("[" * 100_000)
    for command in ("predict", "show"):
        args = E1_ACTION if command == "predict" else []
        assert_one_line_error(run(command, tmp_path / "deep.json", *args), "nested too deeply")


def test_logic_sampling_is_bounded(files):
    r = run("predict", files / "m1.json", *E1_ACTION, "--method", "logic", "--samples", 10**11)
    assert_usage_error(r, "--samples", "10000000")


def test_outputs_with_the_longest_legal_names_are_written(files, tmp_path):
    long = "t" * 245  # legal (255 at most with the suffix); the temporary name must fit too
    r = run("table", "build", files / "m1.json", "--out", tmp_path / f"{long}.json")
    assert r.exit_code == 0, r.output
    r = run("learn", files / "e1.csv", "--experiment", "e1", "--out", tmp_path / f"{long}.m")
    assert r.exit_code == 0, r.output
    r = run("correct", files / "t1.json", *E1_ACTION, "--out", tmp_path / f"{long}.csv")
    assert r.exit_code == 0, r.output
    assert len(list(tmp_path.iterdir())) == 3


def test_a_model_path_that_looks_like_markup_is_written_and_named(files, tmp_path):
    out = tmp_path / "a[/b]c.json"
    r = run("learn", files / "e1.csv", "--experiment", "e1", "--out", out)
    assert r.exit_code == 0, r.output
    assert "a[/b]c.json" in r.output and load_model(out).space.names[0] == "xOff_1"


@pytest.mark.parametrize("sample", ["1e30", "9223372036854775808", "1.5"])
def test_a_sample_label_that_would_not_survive_being_written_out_is_refused(
    files, tmp_path, sample
):
    actions = tmp_path / "a.csv"
    actions.write_text(f"xOff_1,yOff_1,dropOff_1,sample\n0.01,0.0,0.02,{sample}\n")
    out = tmp_path / "fixed.csv"
    r = run("correct", files / "t1.json", "--input", actions, "--out", out)
    assert_one_line_error(r, "sample in row 1", "whole number in [-2^63, 2^63)")
    assert not out.exists()


def test_values_take_a_unit_and_a_millimetre_value_is_answered_with_the_metres_to_give():
    model = "benchmarks/results/models/e1.json"
    metres = json.loads(run("predict", model, "xOff_1=0.02", "yOff_1=0", "dropOff_1=0.01",
                            "--json").stdout)["p"]  # fmt: skip
    for x, d in (("20mm", "10mm"), ("2cm", "1cm"), ("0.02m", "0.01m")):
        r = run("predict", model, f"xOff_1={x}", "yOff_1=0", f"dropOff_1={d}", "--json")
        assert r.exit_code == 0, r.output
        assert json.loads(r.stdout)["p"] == metres
    r = run("predict", model, "xOff_1=20", "yOff_1=0", "dropOff_1=0.01")
    line = assert_one_line_error(r, "give xOff_1=0.02 (or xOff_1=20mm)")
    assert "--clip" not in (line or r.output)


def test_evidence_takes_1_text_and_true_alike():
    model = search.load_balance("benchmarks/results/models/e2_3stack.json")
    plan = {f"{t}_{k}": 0.0 for k in (1, 2, 3) for t in ("xOff", "yOff")}
    plan |= {f"dropOff_{k}": 0.01 for k in (1, 2, 3)}
    ps = {model.p(plan, evidence={"onTop_1": e}) for e in (1, "1", True, 1.0)}
    assert len(ps) == 1
