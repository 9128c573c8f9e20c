"""The online study (``benchmarks/online.py``) at a tiny scale: both modes on the same towers
and draws at every noise level, online equal to the whole plan without the hand's error, the
paired difference recounted from the towers, and a rerun that reuses every evaluation."""

from __future__ import annotations

import json

import pytest

from benchmarks import online


def test_the_study_pairs_both_modes_and_a_rerun_reuses_them(tmp_path, capsys):
    args = ["--n", "150", "--out-dir", str(tmp_path / "data"), "--results", str(tmp_path)]
    record = online.main(args)
    assert [row["noise"] for row in record["levels"]][0] == "none"
    none = record["levels"][0]
    assert none["plan"]["prevented"] == none["online"]["prevented"]
    assert none["paired"]["online_only"] == none["paired"]["plan_only"] == 0
    for row in record["levels"]:
        p = row["paired"]
        assert (
            p["failures"]
            == row["plan"]["baseline"]["failures"]
            == row["online"]["baseline"]["failures"]
        )
        # the difference in prevented failures is the towers saved by one mode and not the other
        assert row["online"]["prevented"] - row["plan"]["prevented"] == pytest.approx(
            (p["online_only"] - p["plan_only"]) / p["failures"]
        )
    assert [c["camera"] for c in record["cameras"]] == ["xy=0.5mm", "xy=1mm", "xy=2mm"]
    for c in record["cameras"]:  # the camera's runs are paired with the whole plan too
        assert c["paired"]["failures"] == record["levels"][2]["paired"]["failures"]
        assert c["online"]["conditions"]["observation_noise"]["xy"] == c["xy"]
    assert json.loads((tmp_path / "online.json").read_text())["n"] == 150
    assert "online - plan" in (tmp_path / "online.md").read_text()
    evals = sorted((tmp_path / "data" / "eval").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in evals]
    online.main(args)
    assert [p.stat().st_mtime_ns for p in evals] == stamps  # reused, not recomputed
