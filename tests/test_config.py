"""Profiles, per-env facts, overrides and config validation: clear errors before any training."""

import dataclasses
import json
from pathlib import Path

import pytest

from c2algos.codesign import RunConfig
from c2algos.codesign.config import field_docs
from c2bench import PROFILES, RunSettings, resolve_config, resolve_run
from c2bench.profiles import load_profile, parse_assignment
from c2bench.rundir import config_sha256


def test_defaults_are_the_papers_values():
    paper = resolve_config("C2HalfCheetah-v0", "c2", "paper")
    # The paper's appendix table, Algorithm 1's schedule and the official initial designs.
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
    assert (paper.beta_rule, paper.policy_delay) == ("paper", 1)  # Eq. 13, gains 3e-5, 8e-5
    assert paper.net_arch == [200, 200, 200, 200]
    assert paper.initial_designs[1] == [1.0, 0.5, 1.0, 0.5, 1.0, 0.5]
    assert paper.beta_target_return == 5.0 * 1000  # envs.toml: reward per step x length
    assert json.loads(json.dumps(paper.to_dict())) == paper.to_dict()
    # The paper profile is the defaults but for the rule of beta.
    assert set(load_profile("paper")[1]) == {"description", "beta_rule"}
    assert (RunConfig().beta_rule, RunConfig().q_normaliser) == ("derived", "data")


def test_profiles_list_only_what_differs():
    assert set(PROFILES) >= {"smoke", "quick", "tenth", "paper"}
    defaults = RunConfig()
    for name in PROFILES:
        values = load_profile(name)[1]
        assert isinstance(values.pop("description"), str)  # a label, not a config field
        for key, value in values.items():
            assert value != getattr(defaults, key), f"{name}.toml repeats the default of {key}"


def test_tenth_profile_is_a_tenth_of_the_papers_schedule():
    tenth = resolve_config("C2Quadruped-v0", "c2", "tenth")
    assert (tenth.n_initial_designs, tenth.initial_episodes) == (5, 30)
    assert (tenth.design_iterations - 5, tenth.episodes_per_design) == (15, 10)
    assert (tenth.ind_updates_per_episode, tenth.pop_updates_per_episode) == (1000, 250)
    assert (tenth.batch_size, tenth.net_arch, tenth.surrogate_states) == (256, [128, 128], 32)
    assert (tenth.search_random_steps, tenth.search_bo_steps, tenth.eval_episodes) == (30, 30, 3)
    assert len(tenth.initial_designs) == 5  # the env's fixed list, the same for every method


def test_every_field_has_a_doc_and_the_help_reads_them():
    docs = field_docs()
    assert set(docs) == {f.name for f in dataclasses.fields(RunConfig)}
    assert "one of ['bf16', 'fp32']" in docs["precision"]
    assert "in (0.0, 1.0]" in docs["gamma"]


def test_profile_file_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("episode_length = 50\ndesign_iterations = 2\nn_initial_designs = 1\n")
    settings = resolve_run("C2Ant-v0", "c2", str(path))
    config = settings.config
    assert (settings.profile, config.episode_length, config.batch_size) == ("mine", 50, 256)
    assert resolve_config("C2Ant-v0", "c2", str(path)) == config


def test_assignments_are_parsed_as_toml():
    assert parse_assignment("net_arch=[32, 32]") == ("net_arch", [32, 32])
    assert parse_assignment("search_sampler=tpe") == ("search_sampler", "tpe")
    assert parse_assignment("alpha = 2.5") == ("alpha", 2.5)
    assert parse_assignment("include_cfrc_ext_in_observation=false") == (
        "include_cfrc_ext_in_observation",
        False,
    )
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_assignment("alpha")


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"batch_size": 0}, r"batch_size = 0 is outside the allowed range \[1, inf\]"),
        ({"gamma": 1.5}, r"gamma = 1.5 is outside the allowed range \(0.0, 1.0\]"),
        ({"search_sampler": "bogus"}, "search_sampler = 'bogus' must be one of"),
        ({"n_initial_designs": 9, "design_iterations": 3}, "n_initial_designs = 9 must be <="),
        ({"beta_init": 2.0}, r"beta_init = 2.0 is outside \[beta_min, beta_max\]"),
        ({"net_arch": []}, "net_arch"),
        ({"batch_size": True}, "batch_size = True must be of type int"),
        ({"alpha": "0.4"}, "alpha = '0.4' must be of type float"),
        ({"episode_lenght": 10}, r"unknown config key\(s\) \['episode_lenght'\]"),
        ({"seed": 3}, r"\['seed'\] cannot be overridden: use the command-line flag"),
    ],
)
def test_invalid_config_values_are_named(overrides, message):
    with pytest.raises(ValueError, match=message):
        resolve_config("C2HalfCheetah-v0", "c2", "smoke", overrides=overrides)


def test_unknown_profile():
    with pytest.raises(ValueError, match="unknown profile 'huge'"):
        resolve_config("C2HalfCheetah-v0", "c2", "huge")


def test_a_saved_config_without_a_new_key_reads_as_what_its_run_did():
    # Runs saved before q_normaliser existed normalised the individual's Q with pi(s).
    saved = resolve_config("C2HalfCheetah-v0", "c2", "smoke").to_dict()
    del saved["q_normaliser"]
    assert RunConfig.from_saved(saved).q_normaliser == "policy"
    assert RunConfig.from_dict(saved).q_normaliser == "data"  # a new config: the default
    saved["q_normaliser"] = "data"
    assert RunConfig.from_saved(saved).q_normaliser == "data"


def test_the_official_method_applies_its_settings_under_explicit_overrides():
    from c2algos.codesign.methods import OFFICIAL_C2_SETTINGS

    official = resolve_config("C2HalfCheetah-v0", "c2_official", "tenth")
    for key, value in OFFICIAL_C2_SETTINGS.items():
        assert getattr(official, key) == value, key
    # R_target 10000 (the official code's HalfCheetah value), not envs.toml's 5 per step.
    assert official.beta_target_return == 10000.0 and official.net_arch == [128, 128]
    paper = resolve_config("C2HalfCheetah-v0", "c2", "tenth")
    assert (paper.policy_delay, paper.clear_ind_buffer, paper.grad_clamp) == (1, True, None)
    mine = resolve_config("C2HalfCheetah-v0", "c2_official", "tenth", overrides={"policy_delay": 3})
    assert mine.policy_delay == 3 and mine.grad_clamp == 1.0


def test_method_settings_must_be_config_keys():
    from c2algos.codesign import MethodSpec

    with pytest.raises(ValueError, match=r"settings \['polcy_delay'\] are no config keys"):
        MethodSpec("x", "x", "td3", "td3", "bo", settings={"polcy_delay": 2})


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("q_normaliser", "mean", r"q_normaliser = 'mean' must be one of \['policy', 'data'\]"),
        ("grad_clamp", 0.0, r"grad_clamp = 0.0 is outside the allowed range \(0.0, inf\]"),
        ("probe_designs", -1, r"probe_designs = -1 is outside the allowed range \[0, inf\]"),
        ("clear_ind_buffer", "no", r"clear_ind_buffer = 'no' must be of type bool"),
    ],
)
def test_new_keys_are_validated(key, value, match):
    with pytest.raises(ValueError, match=match):
        resolve_config("C2HalfCheetah-v0", "c2", "smoke", overrides={key: value})


def test_the_profile_labels_the_run_and_the_algorithm_config_holds_none():
    settings = resolve_run("C2HalfCheetah-v0", "c2", "tenth")
    assert settings.profile == "tenth" and "tenth of the paper" in settings.description
    assert not {"profile", "description"} & set(dataclasses.asdict(settings.config))
    with pytest.raises(ValueError, match=r"unknown config key\(s\) \['description'\]"):
        resolve_config("C2HalfCheetah-v0", "c2", "smoke", overrides={"description": "x"})


def test_a_committed_config_json_reads_back_to_the_same_file_and_hash():
    path = Path(__file__).parents[1] / "benchmarks/results/tenth/runs/halfcheetah"
    saved = json.loads((path / "C2HalfCheetah-v0/c2/seed0/config.json").read_text())
    settings = RunSettings.from_saved(saved)
    assert settings.profile == "tenth" and settings.config.beta_rule == "derived"
    read = settings.to_dict()
    assert {k: read[k] for k in saved} == saved
    added = set(read) - set(saved)  # fields added since: what the run did (their defaults)
    assert all(read[k] == getattr(RunConfig(), k) for k in added)
    assert config_sha256(settings.to_dict()) == config_sha256(saved)
    with pytest.raises(ValueError, match="profile = 3 must be a string"):
        RunSettings.from_saved({**saved, "profile": 3})
