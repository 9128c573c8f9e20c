"""How a job's parts share out over the local workers."""

import pytest

from mjxstack.run import balance_hint


@pytest.mark.parametrize(
    ("n", "part_size", "workers", "suggested"),
    [
        (12_000, 4096, 2, 6000),  # 3 parts on 2 workers: one part would run alone
        (40_000, 4096, 4, 5000),  # 10 parts on 4 workers
    ],
)
def test_uneven_parts_get_a_part_size_that_shares_evenly(n, part_size, workers, suggested):
    hint = balance_hint(n, part_size, workers)
    assert hint is not None and f"--part-size {suggested} " in hint
    parts = -(-n // suggested)
    assert parts % workers == 0


@pytest.mark.parametrize(
    ("n", "part_size", "workers"),
    # even; many parts; one worker; fewer parts than workers (one part runs in-process)
    [(8192, 4096, 2), (800_000, 4096, 2), (100, 4096, 1), (4_000, 4096, 2), (10_000, 4096, 4)],
)
def test_even_or_many_parts_get_no_hint(n, part_size, workers):
    assert balance_hint(n, part_size, workers) is None


def test_even_part_size_is_what_the_hint_suggests():
    from mjxstack.run import even_part_size

    assert even_part_size(12_000, 4096, 2) == 6000
    assert even_part_size(40_000, 4096, 2) == 4096  # 10 parts already share out
    assert even_part_size(800_000, 4096, 2) == 4096
    assert even_part_size(4_000, 4096, 1) == 4096  # one worker: nothing to share


def test_suggested_part_counts_divide_over_the_workers_even_when_parts_are_tiny():
    from mjxstack.run import even_part_size

    for n in range(1, 400):
        for part_size in (1, 2, 3, 5, 24, 100):
            for workers in (2, 3, 4, 11):
                size = even_part_size(n, part_size, workers)
                if size != part_size:
                    assert (-(-n // size)) % workers == 0, (n, part_size, workers, size)
