"""The transfer driver end to end at tiny scale (native backend): every scene and mode scored,
the adaptation curve with the reference beside it, and a rerun that simulates nothing."""

from __future__ import annotations

import json

from benchmarks import transfer


def test_the_driver_scores_every_scene_and_the_curve_and_a_rerun_reuses_it(tmp_path):
    argv = ["--n", "120", "--curve", "0,80,240", "--out-dir", str(tmp_path / "data"),
            "--results", str(tmp_path / "results")]  # fmt: skip
    r = transfer.main(argv)
    assert [(s["cubes"], s["cube_size"]) for s in r["scenes"]] == [
        (3, 0.05), (4, 0.05), (5, 0.05), (3, 0.04), (3, 0.06)
    ]  # fmt: skip
    for s in r["scenes"]:
        for mode in transfer.MODES:
            ev = s["evaluations"][mode]
            assert ev["n"] == 120 and ev["n_cubes"] == s["cubes"] and 0 <= ev["prevented"] <= 1
    points = r["curve"]["points"]
    assert [p["new_towers"] for p in points] == [0, 80, 240]
    assert points[0]["sharpness"]["reference"] is None  # no towers: no black box
    assert points[1]["sharpness"]["reference"]["n"] == 120
    assert r["curve"]["scratch"]["new_towers"] == 240
    for chosen in (points[1]["rechosen"], points[2]["rechosen"], r["curve"]["scratch"]["rechosen"]):
        assert 0 < chosen["options"]["epsilon"] <= chosen["options"]["target"] < 1
        assert chosen["evaluation"]["n"] == 120
    page = (tmp_path / "results" / "transfer.md").read_text()
    assert page.count("| plan |") == 5 and "240, from scratch" in page
    saved = json.loads((tmp_path / "results" / "transfer.json").read_text())
    assert saved["scenes"][1]["evaluations"] == r["scenes"][1]["evaluations"]
    evals = sorted((tmp_path / "data" / "eval").iterdir())
    again = transfer.main(argv)
    assert sorted((tmp_path / "data" / "eval").iterdir()) == evals
    assert again["curve"] == json.loads(json.dumps(r["curve"]))
