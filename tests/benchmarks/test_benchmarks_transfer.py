"""The transfer driver end to end at tiny scale (native backend): every scene and mode scored,
the adaptation curve with the reference beside it, and a rerun that simulates nothing."""

from __future__ import annotations

import json

from benchmarks import transfer


def test_the_driver_scores_every_scene_and_the_curve_and_a_rerun_reuses_it(tmp_path):
    argv = ["--n", "120", "--curve", "0,80,240", "--height-train-n", "100", "--out-dir",
            str(tmp_path / "data"), "--results", str(tmp_path / "results")]  # fmt: skip
    r = transfer.main(argv)
    assert [(s["cubes"], s["cube_size"]) for s in r["scenes"]] == [
        (3, 0.05), (4, 0.05), (5, 0.05), (3, 0.04), (3, 0.06)
    ]  # fmt: skip
    for s in r["scenes"]:
        for mode in transfer.MODES:
            ev = s["evaluations"][mode]
            assert ev["n"] == 120 and ev["n_cubes"] == s["cubes"] and 0 <= ev["prevented"] <= 1
    assert [c["cubes"] for c in r["curves"]] == [4, 5]
    assert r["curves"][1]["points"][1]["evaluation"]["n_cubes"] == 5
    points = r["curves"][0]["points"]
    assert [p["new_towers"] for p in points] == [0, 80, 240]
    assert points[0]["sharpness"]["reference"] is None  # no towers: no black box
    assert points[1]["sharpness"]["reference"]["n"] == 120
    assert r["curves"][0]["scratch"]["new_towers"] == 240
    scratch = r["curves"][0]["scratch"]
    # at this scale the held-out fifth of 80-240 new towers holds too few that stood: no
    # choice of thresholds rests on them, and the page says so
    for chosen in (points[1]["rechosen"], points[2]["rechosen"], scratch["rechosen"]):
        assert "that stood: it needs at least 30 of each" in chosen["refused"]
    assert points[1]["scratch"]["evaluation"]["n"] == 120 and "scratch" not in points[2]
    assert [h["cubes"] for h in r["heights"]] == [1, 2, 3, 4, 5, 6]
    for h in r["heights"]:
        assert h["ours"]["n_cubes"] == h["paper"]["n_cubes"] == h["cubes"]
        assert h["sharpness"]["reference"]["n"] == 120
    assert [v["cubes"] for v in r["threshold_view"]] == [4, 5, 6]
    assert r["threshold_view"][0]["towers"] == 100
    assert (tmp_path / "results" / "transfer_height.png").stat().st_size > 10_000
    page = (tmp_path / "results" / "transfer.md").read_text()
    assert page.count("| plan |") == 5 and page.count("240, from scratch") == 2
    assert "refused: too few held-out towers" in page
    assert "## With a few 5-cube towers" in page
    assert "## Any height: 1 to 6 cubes" in page and "What the prior is worth" in page
    saved = json.loads((tmp_path / "results" / "transfer.json").read_text())
    assert saved["scenes"][1]["evaluations"] == r["scenes"][1]["evaluations"]
    evals = sorted((tmp_path / "data" / "eval").iterdir())
    again = transfer.main(argv)
    assert sorted((tmp_path / "data" / "eval").iterdir()) == evals
    assert again["curves"] == json.loads(json.dumps(r["curves"]))
