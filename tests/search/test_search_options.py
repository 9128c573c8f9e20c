"""Search options as one value: a flag threshold given once is checked once per layer a user
calls (the command line names the flag, :class:`search.Query` normalises it) and travels as one
:class:`search.SearchOptions` down to the kernel, never checked again on the way."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

import search
import search.core.options as options_module
from search.cli import app

MODELS = "benchmarks/results/models"
E1 = ["xOff_1=0.028", "yOff_1=0", "dropOff_1=0.01"]
TOWER = [f"{v}_{i}=0.006" for i in (1, 2, 3) for v in ("xOff", "yOff", "dropOff")]


@pytest.fixture
def checks(monkeypatch):
    """How many times the flag threshold 0.7 was checked."""
    seen = []
    original = options_module._open_unit

    def counted(name, value):
        if name == "epsilon" and float(value) == 0.7:
            seen.append(value)
        return original(name, value)

    monkeypatch.setattr(options_module, "_open_unit", counted)
    return seen


@pytest.mark.parametrize(
    ("model", "action"),
    [("e1_paper.json", E1), ("e2_3stack.json", TOWER)],
    ids=["paper", "balance"],
)
def test_an_option_from_the_command_line_is_checked_once_per_layer(checks, model, action):
    r = CliRunner().invoke(app, ["correct", f"{MODELS}/{model}", *action, "--epsilon", "0.7"])
    assert r.exit_code == 0, r.output
    assert "epsilon 0.7" in r.output  # the option reached the answer
    assert len(checks) == 2  # the flag's callback and the Query; nothing below


@pytest.mark.parametrize("model", ["e1_paper.json", "e2_3stack.json"], ids=["paper", "balance"])
def test_an_option_from_python_is_checked_once(checks, model):
    source = search.load_source(f"{MODELS}/{model}")
    action = dict(a.split("=") for a in (E1 if model.startswith("e1") else TOWER))
    answer = search.correct(source, action, search.Query(epsilon=0.7))
    assert answer.epsilon == 0.7
    assert len(checks) == 1


def test_changed_options_keep_the_bound_of_the_target():
    base = search.SearchOptions(epsilon=0.5, target=0.9)
    assert base.replace() is base
    assert base.replace(epsilon=0.6).target == 0.9
    assert search.SearchOptions(epsilon=0.5).replace(epsilon=0.6).target == 0.6
    assert search.Query(epsilon=0.6).options(base).target == 0.9
    with pytest.raises(search.InputError, match=r"\[0.95, 1\), got 0.9"):
        base.replace(epsilon=0.95)
    with pytest.raises(search.InputError, match=r"\[0.95, 1\), got 0.9"):
        search.Query(epsilon=0.95).options(base)
    with pytest.raises(search.InputError, match="epsilon=2"):
        base.replace(epsilon=2)


def test_the_papers_model_refuses_noise_given_inside_the_options():
    from search.paper.synthetic import E1_SIZES, random_model

    model = random_model(1, E1_SIZES, seed=11)
    noisy = search.SearchOptions(noise="xy=2mm")
    action = {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01}
    for call in (
        lambda: search.prevent(model, action, options=noisy),
        lambda: search.build_table(model, options=noisy),
        lambda: model.policy(options=noisy),
    ):
        with pytest.raises(search.InputError, match="answers for the exact action"):
            call()


def test_every_source_builds_its_answers_for_many_from_one_options_value():
    paper = search.load_source(f"{MODELS}/e1_paper.json")
    ours = search.load_source(f"{MODELS}/e2_3stack.json")
    asked = paper.options.replace(epsilon=0.6, target=0.9)
    table = paper.table(asked)
    assert table.options == asked
    assert table.policy(asked) is table  # a table answers for its own options
    with pytest.raises(search.FingerprintError, match="epsilon 0.7"):
        table.policy(asked.replace(epsilon=0.7))
    noisy = ours.options_for(search.Noise(xy=0.002))
    assert ours.policy(noisy).options == noisy and noisy.epsilon == 0.95  # chosen for 2 mm
    assert ours.query_options(search.Query(noise="xy=2mm")) == noisy
    with pytest.raises(search.InputError, match="answers for the exact action"):
        paper.options_for(search.Noise(xy=0.002))


@pytest.fixture
def noise_parses(monkeypatch):
    """Every reading of an execution noise (text, or a value passed through)."""
    import search.core.noise as noise_module

    seen = []
    original = noise_module.parse_noise

    def counted(value):
        seen.append(value)
        return original(value)

    for module in (options_module, noise_module):
        monkeypatch.setattr(module, "parse_noise", counted)
    import search.balance.model as balance_model

    monkeypatch.setattr(balance_model, "parse_noise", counted)
    return seen


@pytest.mark.parametrize("command", ["predict", "correct", "explain"])
def test_a_noise_from_the_command_line_is_read_once(noise_parses, command):
    args = [command, f"{MODELS}/e2_3stack.json", *TOWER, "--noise", "xy=2mm,drop=1mm"]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    assert noise_parses == ["xy=2mm,drop=1mm"]  # the flag's callback; nothing below
    model = search.load_balance(f"{MODELS}/e2_3stack.json")
    chosen = model.options_for(search.parse_noise("xy=2mm,drop=1mm")).epsilon
    arrived = "noise xy=2mm,drop=1mm" if command == "predict" else f"{chosen:g}"
    assert chosen != model.options.epsilon and arrived in r.output  # the noise arrived


def test_a_noise_from_python_is_read_once(noise_parses):
    source = search.load_source(f"{MODELS}/e2_3stack.json")
    action = dict(a.split("=") for a in TOWER)
    answer = search.correct(source, action, search.Query(noise="xy=2mm"))
    assert answer.noise.xy == 0.002 and noise_parses == ["xy=2mm"]
