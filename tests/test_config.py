"""Profiles, overrides and config validation: clear errors before any training."""

import json

import pytest

from c2algos.codesign import PROFILES, resolve_config
from c2algos.codesign.config import parse_override


def test_shipped_profiles_resolve_and_validate():
    assert set(PROFILES) >= {"smoke", "quick", "paper"}
    paper = resolve_config("C2HalfCheetah-v0", "c2", "paper")
    # The paper's appendix table and the official initial designs.
    assert (paper.batch_size, paper.learning_rate, paper.tau) == (256, 3e-4, 0.005)
    assert (paper.target_policy_noise, paper.target_noise_clip, paper.alpha) == (0.2, 0.5, 0.4)
    assert (paper.pop_buffer_size, paper.ind_buffer_size, paper.init_buffer_size) == (
        10**7,
        10**6,
        10**6,
    )
    assert (paper.search_random_steps, paper.search_bo_steps, paper.episode_length) == (
        30,
        30,
        1000,
    )
    assert (paper.beta_kp, paper.beta_kd) == (3e-5, 8e-5)
    assert paper.initial_designs["C2HalfCheetah-v0"][1] == [1.0, 0.5, 1.0, 0.5, 1.0, 0.5]
    assert json.loads(json.dumps(paper.to_dict()))["profile"] == "paper"


def test_profile_file_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("episode_length = 50\ndesign_iterations = 2\nn_initial_designs = 1\n")
    config = resolve_config("C2Ant-v0", "c2", str(path))
    assert (config.profile, config.episode_length, config.batch_size) == ("mine", 50, 256)


def test_overrides_are_parsed_as_toml():
    assert parse_override("net_arch=[32, 32]") == ("net_arch", [32, 32])
    assert parse_override("search_sampler=tpe") == ("search_sampler", "tpe")
    assert parse_override("alpha = 2.5") == ("alpha", 2.5)
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_override("alpha")


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"batch_size": 0}, "batch_size = 0 must be an integer >= 1"),
        ({"gamma": 1.5}, r"gamma = 1.5 is outside the allowed range \(0.0, 1.0\]"),
        ({"search_sampler": "bogus"}, "search_sampler = 'bogus' must be one of"),
        ({"n_initial_designs": 9, "design_iterations": 3}, "n_initial_designs = 9 must be <="),
        ({"beta_init": 2.0}, r"beta_init = 2.0 is outside the allowed range \[0.0, 1.0\]"),
        ({"net_arch": []}, "net_arch"),
        ({"episode_lenght": 10}, r"unknown config key\(s\) \['episode_lenght'\]"),
    ],
)
def test_invalid_config_values_are_named(overrides, message):
    with pytest.raises(ValueError, match=message):
        resolve_config("C2HalfCheetah-v0", "c2", "smoke", overrides=overrides)


def test_unknown_profile():
    with pytest.raises(ValueError, match="unknown profile 'huge'"):
        resolve_config("C2HalfCheetah-v0", "c2", "huge")
