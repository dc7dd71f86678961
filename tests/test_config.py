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


def test_a_config_is_frozen_and_checks_itself_however_it_is_made(tmp_path):
    config = resolve_config("C2HalfCheetah-v0", "c2", "smoke")
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.batch_size = 0
    profile = tmp_path / "mine.toml"
    profile.write_text("batch_size = 0\n")
    made = {
        "code": lambda: RunConfig(env_id="C2HalfCheetah-v0", batch_size=0),
        "replace": lambda: dataclasses.replace(config, batch_size=0),
        "dict": lambda: RunConfig.from_dict({**config.to_dict(), "batch_size": 0}),
        "saved": lambda: RunConfig.from_saved({**config.to_dict(), "batch_size": 0}),
        "profile": lambda: resolve_config("C2HalfCheetah-v0", "c2", str(profile)),
        "override": lambda: resolve_config(
            "C2HalfCheetah-v0", "c2", "smoke", overrides={"batch_size": 0}
        ),
    }
    for path, make in made.items():
        with pytest.raises(ValueError) as caught:
            make()
        assert str(caught.value) == ("batch_size = 0 is outside the allowed range [1, inf]"), path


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


# ----------------------------------------------------------------------------- hostile values
HUGE = 10**400  # an int no float holds


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        # OverflowError in profiles.py (episode_length x R_target per step) before the fix.
        ({"episode_length": HUGE}, r"episode_length = 1000\S*\.\.\.0* \(401 digits\) is too "),
        ({"batch_size": 2**63}, r"batch_size = 9223372036854775808 is too large: at most 2\*\*63"),
        ({"ucb_kappa": HUGE}, r"ucb_kappa = \S+ \(401 digits\) must be a finite number in \["),
        ({"alpha": HUGE}, r"alpha = \S+ \(401 digits\) must be a finite number in \[0.0, inf\]"),
        ({"initial_designs": [[1.0, HUGE]]}, r"initial_designs = .* finite numbers"),
        ({"ucb_kappa": 1e308}, r"ucb_kappa = 1e\+308 is outside the allowed range \[0.0, 100.0\]"),
        (
            {"net_arch": [100000000, 100000000]},
            r"net_arch = \[100000000, 100000000\] must be .* ints in \[1, 4096\]",
        ),
        ({"net_arch": [64, 4097]}, r"ints in \[1, 4096\]"),
    ],
)
def test_huge_and_absurd_values_are_refused_in_one_short_line(overrides, message):
    with pytest.raises(ValueError, match=message) as caught:
        resolve_config("C2HalfCheetah-v0", "c2", "smoke", overrides=overrides)
    assert "\n" not in str(caught.value) and len(str(caught.value)) < 300


def test_the_largest_allowed_values_pass():
    config = resolve_config(
        "C2HalfCheetah-v0",
        "c2",
        "smoke",
        overrides={"net_arch": [4096, 1], "ucb_kappa": 100.0, "pso_particles": 2**63 - 1},
    )
    assert config.net_arch == [4096, 1] and config.ucb_kappa == 100.0


FLOAT_FIELDS = [f.name for f in dataclasses.fields(RunConfig) if f.metadata["kind"] is float]


@pytest.mark.parametrize("key", FLOAT_FIELDS)
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_every_float_field_refuses_nan_and_infinities(key, bad):
    with pytest.raises(ValueError, match=rf"^{key} = -?(nan|inf) must be a finite number"):
        RunConfig(**{key: bad}).validate()


def test_a_profile_value_of_1000_digits_is_refused_not_a_traceback(tmp_path):
    for key in ("ucb_kappa", "episode_length", "beta_target_return_per_step"):
        path = tmp_path / f"{key}.toml"
        path.write_text(f"{key} = {10**1000}\n")
        with pytest.raises(ValueError, match=rf"{key} = 1000\S+ \(1001 digits\)") as caught:
            resolve_config("C2HalfCheetah-v0", "c2", str(path))
        assert len(str(caught.value)) < 300


def test_a_huge_string_in_a_profile_is_cut_in_the_message(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text(f'search_sampler = "{"a" * 10_000_000}"\n')
    with pytest.raises(
        ValueError, match=r"search_sampler = 'aaa+\.\.\.a+' must be one of"
    ) as caught:
        resolve_config("C2HalfCheetah-v0", "c2", str(path))
    assert len(str(caught.value)) < 300
    path.write_text(f"{'k' * 10_000_000} = 1\n")  # a huge unknown key
    with pytest.raises(ValueError, match=r"unknown config key\(s\) \['kkk+\.\.\.k+'\]") as caught:
        resolve_config("C2HalfCheetah-v0", "c2", str(path))
    assert len(str(caught.value)) < 3000  # the message lists the known keys


def test_a_profile_that_is_not_utf8_or_not_toml_names_the_file_and_line(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes("# réglages\nepisode_length = 50\n".encode("latin-1"))
    with pytest.raises(ValueError, match=rf"^profile file {path}: not UTF-8 text \(byte 0xe9 at "):
        resolve_config("C2HalfCheetah-v0", "c2", str(path))
    path = tmp_path / "broken.toml"
    path.write_text("episode_length = 50\nalpha = 0.3x\n")
    with pytest.raises(
        ValueError,
        match=rf"^profile file {path}: not valid TOML: .*\(at line 2, column \d+\): "
        r"'alpha = 0.3x'$",
    ):
        resolve_config("C2HalfCheetah-v0", "c2", str(path))
    path.write_text("net_arch = [64, 64\n")
    with pytest.raises(ValueError, match=rf"^profile file {path}: not valid TOML: Unclosed"):
        resolve_config("C2HalfCheetah-v0", "c2", str(path))


def test_the_seed_range_is_numpys():
    assert "in [0, 4294967295]" in field_docs()["seed"]
    RunConfig(seed=2**32 - 1).validate()
    with pytest.raises(ValueError, match=r"seed = 4294967296 is outside the allowed range"):
        RunConfig(seed=2**32).validate()
