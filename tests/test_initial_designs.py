"""How the initial designs are drawn (``initial_design_rule``): today's rule unchanged, the
size-stratified rule spanning overall scale, the space-filling ones, validation."""

import dataclasses

import numpy as np
import pytest
from budgets import tiny_config

import c2envs  # noqa: F401
from c2algos.codesign import RunConfig
from c2algos.codesign.initial_designs import INITIAL_DESIGN_RULES, drawn_initial_designs
from c2algos.codesign.loop import CoDesign, derive_seed
from c2bench import resolve_config

LOW, HIGH = np.full(8, 0.5), np.full(8, 1.5)  # the Ant's box


def unit_means(designs):
    return ((designs - LOW) / (HIGH - LOW)).mean(axis=1)


def test_size_stratified_designs_span_the_scale_range():
    for seed in range(5):
        designs = drawn_initial_designs("size_stratified", 5, LOW, HIGH, seed)
        assert designs.shape == (5, 8)
        assert np.all(designs >= LOW) and np.all(designs <= HIGH)
        means = np.sort(unit_means(designs))
        # one mean per fifth of [0, 1]: the smallest robot below 0.2, the largest above 0.8
        for k, m in enumerate(means):
            assert k / 5 - 1e-12 <= m <= (k + 1) / 5 + 1e-12
        assert np.ptp(designs.mean(axis=1)) > 0.6  # in scale units (0.5 -> 1.5)
        assert np.all(designs.std(axis=1) > 0)  # coordinates vary around each level
    # uniform draws, the default rule's, never leave the middle of the size range
    uniform = np.random.default_rng(0).uniform(LOW, HIGH, size=(1000, 8))
    assert np.ptp(unit_means(uniform)) < 0.8
    assert np.array_equal(
        drawn_initial_designs("size_stratified", 5, LOW, HIGH, 3),
        drawn_initial_designs("size_stratified", 5, LOW, HIGH, 3),
    )


@pytest.mark.parametrize("rule", ["sobol", "lhs"])
def test_space_filling_rules_fill_the_box(rule):
    designs = drawn_initial_designs(rule, 8, LOW, HIGH, 0)
    assert designs.shape == (8, 8) and np.all(designs >= LOW) and np.all(designs <= HIGH)
    if rule == "lhs":  # one design in each eighth of every coordinate
        cells = np.floor((designs - LOW) / (HIGH - LOW) * 8).astype(int)
        assert all(sorted(cells[:, j]) == list(range(8)) for j in range(8))
    assert not np.array_equal(designs, drawn_initial_designs(rule, 8, LOW, HIGH, 1))


def test_the_default_rule_gives_todays_designs_and_a_named_rule_its_set():
    config = tiny_config("C2Ant-v0", n_initial_designs=3, design_iterations=3)
    assert config.initial_design_rule == "default_then_uniform"
    assert len(config.initial_designs) == 5  # envs.toml's fixed designs, as before
    config = dataclasses.replace(config, initial_designs=[])
    loop = CoDesign(config)
    try:  # today's rule: the default design, then a uniform draw of the iteration's stream
        assert loop.choose_design(0)["morph"] == loop.env.unwrapped.default_morph.tolist()
        rng = np.random.default_rng(derive_seed(config.seed, 1, 1))
        np.testing.assert_array_equal(
            loop.choose_design(1)["morph"], rng.uniform(loop.space.low, loop.space.high)
        )
    finally:
        loop.env.close()
    stratified = tiny_config(
        "C2Ant-v0",
        n_initial_designs=3,
        design_iterations=3,
        initial_design_rule="size_stratified",
        seed=2,
    )
    assert stratified.initial_designs == []  # the env's fixed designs belong to the default
    loop = CoDesign(stratified)
    try:
        chosen = np.array([loop.choose_design(i)["morph"] for i in range(3)])
    finally:
        loop.env.close()
    expected = drawn_initial_designs("size_stratified", 3, LOW, HIGH, derive_seed(2, 0, 2_000_000))
    np.testing.assert_allclose(chosen, expected)
    assert np.ptp(unit_means(chosen)) > 1 / 3


def test_listed_designs_come_first_whatever_the_rule():
    config = resolve_config(
        "C2Ant-v0",
        "c2",
        "smoke",
        overrides={"initial_design_rule": "lhs", "initial_designs": [[1.0] * 8]},
    )
    assert config.initial_designs == [[1.0] * 8]


def test_a_bad_rule_is_one_line_naming_the_rules():
    with pytest.raises(ValueError) as err:
        RunConfig(initial_design_rule="stratified").validate()
    message = str(err.value)
    assert "\n" not in message and "initial_design_rule = 'stratified' must be one of" in message
    assert all(rule in message for rule in INITIAL_DESIGN_RULES)
    with pytest.raises(ValueError, match="not a drawn rule"):
        drawn_initial_designs("default_then_uniform", 5, LOW, HIGH, 0)
