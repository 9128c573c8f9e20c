"""The time per tower by height (``sim_throughput.py --heights``) on the native backend: one row
per height and backend, each simulating towers of that height (MJX is left out: a compile per
height takes minutes here)."""

from __future__ import annotations

import json

from benchmarks import sim_throughput


def test_by_height_times_towers_of_each_height(capsys):
    sim_throughput.main(["--heights", "1,3", "--e2-n", "16", "--batch", "8", "--backends",
                         "native"])  # fmt: skip
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line[:1] == "{"]
    assert [(r["cubes"], r["backend"], r["n"]) for r in rows] == [
        (1, "native", 16),
        (3, "native", 16),
    ]
    assert all(r["ms_cpu_per_tower"] > 0 for r in rows)
    assert rows[1]["mean_steps_per_tower"] > rows[0]["mean_steps_per_tower"]  # more stages
