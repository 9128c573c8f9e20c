"""Sampling: counter-based determinism and the resolved distributions (docs/design.md)."""

import numpy as np
import pytest

from mjxstack.errors import ConfigError
from mjxstack.experiments import experiment
from mjxstack.sampling import TruncNormal, Uniform, parse_dist


def test_a_sample_depends_only_on_seed_and_index():
    e = experiment("e2")
    whole = e.sample(7, 0, 1000)
    pieces = np.concatenate([e.sample(7, a, b) for a, b in ((0, 3), (3, 500), (500, 1000))])
    assert whole.tobytes() == pieces.tobytes()
    assert not np.array_equal(whole, e.sample(8, 0, 1000))
    # Streams are independent across variables and cubes.
    assert abs(np.corrcoef(whole[:, 0, 0], whole[:, 1, 0])[0, 1]) < 0.1


def test_e1_is_uniform_on_the_paper_ranges():
    x = experiment("e1").sample(1, 0, 20000)
    assert x.shape == (20000, 1, 3)
    assert x[..., :2].min() >= -0.03 and x[..., :2].max() <= 0.03
    assert x[..., 2].min() >= 0.005 and x[..., 2].max() <= 0.1
    np.testing.assert_allclose(
        np.quantile(x[:, 0, 0], [0.2, 0.4, 0.6, 0.8]), [-0.018, -0.006, 0.006, 0.018], atol=1.5e-3
    )


def test_e2_quantiles_match_the_papers_discretization():
    # The paper's E2 breaks (its Table 5) are the quintiles/tertiles of N(0, 0.02) truncated to
    # +-0.03 (+-0.004, +-0.014; +-0.007) and dropOff breaks 0.019 / 0.036 of N(0.01, 0.03)
    # truncated to [0.005, 0.1].
    x = experiment("e2").sample(3, 0, 100000)
    np.testing.assert_allclose(
        np.quantile(x[:, 0, 0], [0.2, 0.4, 0.6, 0.8]), [-0.014, -0.004, 0.004, 0.014], atol=1e-3
    )
    np.testing.assert_allclose(np.quantile(x[:, 2, 1], [1 / 3, 2 / 3]), [-0.007, 0.007], atol=1e-3)
    np.testing.assert_allclose(np.quantile(x[:, 1, 2], [1 / 3, 2 / 3]), [0.019, 0.036], atol=1.5e-3)


def test_user_distributions_and_cube_count():
    e = experiment("e1", n_cubes=2, dists=["xOff_2=uniform(0,0.01)", "dropOff=normal(0.02,0.01)"])
    assert e.dist("xOff", 2) == Uniform(0.0, 0.01)
    assert e.dist("xOff", 1) == Uniform(-0.03, 0.03)
    assert isinstance(e.dist("dropOff", 1), TruncNormal)
    x = e.sample(0, 0, 5000)
    assert x[:, 1, 0].min() >= 0 and x[:, 1, 0].max() <= 0.01
    assert e.describe()["xOff_2"] == "uniform(0, 0.01)"


@pytest.mark.parametrize(
    "text, match",
    [
        ("xOff=gauss(0,1)", "expected NAME="),
        ("zOff=uniform(0,1)", "unknown variable"),
        ("xOff=uniform(0.01,0)", "lo < hi"),
        ("xOff=uniform(-1,1)", "valid range"),
        ("xOff=normal(0,-1)", "sd > 0"),
        ("xOff=uniform(a,b)", "numbers"),
        # non-finite arguments are refused like the others, not sampled as NaN
        ("xOff=normal(nan,0.01)", "'nan' is not a finite number"),
        ("xOff=normal(0,0.01,-inf,0.03)", "'-inf' is not a finite number"),
        ("xOff=uniform(0,inf)", "'inf' is not a finite number"),
    ],
)
def test_bad_distributions_are_clear_errors(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_dist(text)


def test_unknown_experiment_lists_known_ones():
    with pytest.raises(ConfigError, match=r"unknown experiment 'e3'; known: \['e1', 'e2'\]"):
        experiment("e3")


def test_a_normal_with_a_non_finite_mean_is_refused_in_python_too():
    from mjxstack.sampling import TruncNormal

    with pytest.raises(ConfigError, match="finite mean"):
        TruncNormal(float("nan"), 0.01, -0.03, 0.03)
