"""BetaController rules (Eq. 13 and variants) and AdaptiveBCTD3 (Eq. 12)."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from c2algos import AdaptiveBCTD3, BetaController
from c2algos.beta import BetaRule

SMALL = dict(policy_kwargs=dict(net_arch=[32, 32]), seed=0)


def run(controller, returns):
    return [controller.update(r) for r in returns]


def test_paper_rule_follows_eq13_with_clipping():
    c = BetaController(
        kp=0.01,
        kd=0.02,
        target_return=100.0,
        beta_init=0.5,
        beta_min=0.0,
        beta_max=1.0,
        rule="paper",
    )
    betas = run(c, [110.0, 90.0, 95.0, 200.0, -100.0, -50.0])
    # 110: +kp*10, no derivative on the first update; 90: -kp*10 + kd*20; 95: -kp*5 (return rose);
    # 200: +1 -> clipped to 1 (not 1.85); -100: -2 + kd*300 -> stays clipped at 1;
    # -50: -1.5, return rose -> 1 - 1.5 clipped to 0.
    assert betas == pytest.approx([0.6, 0.9, 0.85, 1.0, 1.0, 0.0])
    assert c.last_return == -50.0
    assert c.n_updates == 6


def test_paper_rule_sign_beta_grows_above_target():
    c = BetaController(target_return=-100.0, rule="paper")  # the paper's gains by default
    assert (c.kp, c.kd) == (3e-5, 8e-5)
    assert c.update(900.0) == pytest.approx(0.4 + 3e-5 * 1000)
    c = BetaController(target_return=-100.0, rule="paper")
    assert c.update(-1100.0) == pytest.approx(0.4 - 3e-5 * 1000)


def test_official_rule_adds_the_terms_to_the_fixed_base():
    # The official C2 code's HalfCheetah setting: R_target 10000, the paper's gains.
    c = BetaController(target_return=10_000.0, rule="official")
    betas = run(c, [5000.0, 4000.0, 4000.0, 9000.0, -10_000.0])
    # 5000: 0.4 - 0.15; 4000: 0.4 - 0.18 + 8e-5 * 1000 (a drop); 4000 again: no drop, and no
    # accumulation (Eq. 13 would be at 0.25 + 0.30 - 0.36 = 0.19 by now); 9000: 0.37;
    # -10000: 0.4 - 0.6 + 8e-5 * 19000 = 1.32 -> clipped to 1.
    assert betas == pytest.approx([0.25, 0.30, 0.22, 0.37, 1.0])
    paper = run(BetaController(target_return=10_000.0, rule="paper"), [5000.0, 4000.0])
    assert paper == pytest.approx([0.25, 0.25 - 0.18 + 0.08])  # Eq. 13 accumulates
    low = BetaController(target_return=10_000.0, rule="official", kd=0.0)
    assert low.update(-10_000.0) == 0.0  # 0.4 - 0.6, clipped at beta_min


@pytest.mark.parametrize("rule", ["paper", "zhao", "official"])
def test_target_rules_require_a_target(rule):
    with pytest.raises(ValueError, match="target_return"):
        BetaController(rule=rule)


def improving_then_noisy(n=40, seed=0):
    """A learning curve in [0, 10]: rising returns, then a noisy plateau with a collapse."""
    rng = np.random.default_rng(seed)
    curve = 10 * (1 - np.exp(-np.arange(n) / 8)) + rng.normal(0, 0.4, n)
    curve[25:28] -= 4.0  # a collapse and its recovery
    return np.clip(curve, 0, 10)


def finished_design(controller, returns):
    """Feed one design's returns and start the next design."""
    run(controller, returns)
    controller.start_design()
    return controller


# A first design that climbs to about 1000 with noise: the run's near-optimal level.
FIRST_DESIGN = np.linspace(0.0, 1000.0, 30) + np.random.default_rng(3).normal(0.0, 30.0, 30)


def climbing_far_below_the_target(controller):
    """beta over a new design whose returns climb from far below the run's best."""
    finished_design(controller, FIRST_DESIGN)
    return np.asarray(run(controller, np.linspace(-2000.0, -500.0, 8)))


def at_the_target(controller):
    """beta over a new design whose returns sit at the best of the finished design."""
    finished_design(controller, FIRST_DESIGN)
    return np.asarray(run(controller, FIRST_DESIGN.max() + np.linspace(-5.0, 5.0, 10)))


def test_eq13_intent_beta_falls_while_far_below_the_target():
    # Eq. 13's intent: beta low "when the policy has to be significantly improved".
    betas = climbing_far_below_the_target(BetaController())
    assert np.all(np.diff(np.r_[0.4, betas])[betas > 0] < 0) and betas[-1] == 0.0


def test_eq13_intent_beta_rises_at_the_target():
    betas = at_the_target(BetaController())
    steps = np.diff(np.r_[0.4, betas])
    assert np.all(steps[betas < 1.0] > 0) and betas[-1] == 1.0  # it rises to its clip


def test_relative_rule_reads_a_climb_from_far_below_as_near_optimal():
    # Why "relative" is no longer the default: on the same climb its beta rises above its base
    # (its reference is the design's own lagging average), the opposite of Eq. 13's intent.
    betas = climbing_far_below_the_target(BetaController(rule="relative"))
    assert betas[-1] > 0.4 + 0.2


def test_derived_rule_is_the_default_and_needs_no_target():
    c = BetaController()
    assert c.rule == "derived" and c.target_return is None and (c.kp, c.kd) == (0.1, 0.1)
    # The first design: no finished design, no near-optimal level: the policy has to improve.
    assert run(c, [5.0, 10.0, 20.0, 40.0]) == pytest.approx([0.3, 0.2, 0.1, 0.0])
    c.start_design()
    assert c.beta == 0.4 and c.run_best == 40.0 and c.last_return is None


def test_derived_rule_a_drop_raises_beta():
    climb = finished_design(BetaController(), FIRST_DESIGN)
    drop = finished_design(BetaController(), FIRST_DESIGN)
    run(climb, [0.0, 300.0, 600.0])
    run(drop, [0.0, 1000.0, 600.0])  # the same last return, reached by a drop
    assert drop.beta > climb.beta
    only_d = finished_design(BetaController(kp=0.0), FIRST_DESIGN)
    run(only_d, [800.0])
    assert only_d.update(100.0) > only_d.update(100.0 + 1e-9) - 1e-12  # no drop: no change
    assert only_d.beta > 0.4
    # An ordinary episode-to-episode move is noise, not a drop.
    noise = finished_design(BetaController(kp=0.0), FIRST_DESIGN)
    run(noise, [500.0])
    assert noise.update(490.0) == 0.4


def test_derived_rule_gives_the_same_beta_trajectory_under_affine_rewards():
    second = np.linspace(-300.0, 1200.0, 20) + np.random.default_rng(5).normal(0.0, 60.0, 20)

    def trajectory(a, b):
        c = BetaController()
        betas = run(c, a * FIRST_DESIGN + b)
        c.start_design()
        return betas + run(c, a * second + b)

    base = trajectory(1.0, 0.0)
    np.testing.assert_allclose(trajectory(1000.0, 0.0), base, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(trajectory(0.01, -5000.0), base, rtol=1e-9, atol=1e-12)
    assert min(base) == 0.0 and base[-1] > 0.2  # it moves both ways on these returns


def test_start_design_keeps_what_derived_learnt_and_resets_the_others():
    derived = finished_design(BetaController(), [0.0, 50.0, 100.0])
    assert derived.run_best == 100.0 and derived.spread_weight > 0
    relative = finished_design(BetaController(rule="relative"), [0.0, 50.0, 100.0])
    fresh = BetaController(rule="relative")
    assert relative.state_dict() == fresh.state_dict()
    state = derived.state_dict()
    restored = BetaController()
    restored.load_state_dict(state)
    assert restored.state_dict() == state


def test_relative_rule_needs_no_target():
    c = BetaController(rule="relative")
    assert c.rule == "relative" and c.target_return is None and (c.kp, c.kd) == (0.25, 0.3)
    assert c.update(-3.0) == 0.4  # the first return only sets the reference
    assert c.update(-3.0) == 0.4  # no spread yet: nothing to compare with
    above = c.update(5.0)
    assert above > 0.4  # above the design's running level: more BC, as Eq. 13 above target
    below = BetaController(rule="relative")
    run(below, [5.0, 5.0])
    fallen = below.update(-3.0)  # below the level, and a drop since the last episode
    no_drop = BetaController(rule="relative", kd=0.0)
    run(no_drop, [5.0, 5.0])
    # Below the level alone lowers beta; the drop raises it (Kd > Kp, as in the paper).
    assert no_drop.update(-3.0) < 0.4 < fallen


def test_relative_rule_gives_the_same_beta_at_any_reward_scale():
    returns = improving_then_noisy()
    small = run(BetaController(rule="relative"), returns)  # returns ~0..10
    large = run(BetaController(rule="relative"), 1000.0 * returns)  # ~0..10000
    shifted = run(BetaController(rule="relative"), 900.0 * returns + 1000.0)  # ~1000..10000
    np.testing.assert_allclose(large, small, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(shifted, small, rtol=1e-9, atol=1e-12)
    betas = np.asarray(small[1:])
    # beta moves strictly inside (0, 1), in both directions, without hitting a clip.
    assert np.all((betas > 0.0) & (betas < 1.0))
    assert betas.max() - betas.min() > 0.2
    assert np.any(np.diff(betas) > 0) and np.any(np.diff(betas) < 0)
    assert np.all((betas > 0.4 - 0.25) & (betas < 0.4 + 0.25 + 0.3))


def test_relative_rule_does_not_drift_with_the_number_of_episodes():
    # A long noisy plateau: the paper's rule accumulates, this one stays around beta_init.
    returns = np.random.default_rng(1).normal(100.0, 5.0, 2000)
    betas = np.asarray(run(BetaController(rule="relative"), returns))
    assert abs(betas[1000:].mean() - betas[100:1000].mean()) < 0.02
    assert betas.min() > 0.15 and betas.max() < 0.95


def test_while_returns_improve_relative_beta_rises_and_official_beta_falls():
    # What benchmarks/beta_terms.py measures on the committed runs: a learning curve's returns
    # sit above their lagging moving average, so the relative rule raises beta above its base,
    # while the official rule, with a target above every return, lowers it.
    returns = np.linspace(0.0, 3000.0, 40) + np.random.default_rng(0).normal(0.0, 200.0, 40)
    relative = np.asarray(run(BetaController(rule="relative"), returns))
    official = np.asarray(run(BetaController(rule="official", target_return=10000.0), returns))
    no_drop = np.asarray(run(BetaController(rule="relative", kd=0.0), returns))
    assert np.mean(no_drop[1:] > 0.4) > 0.8  # the proportional term alone: mostly positive
    assert relative[1:].mean() > 0.5 and official.max() < 0.4
    assert official[-1] > official[1]  # nearer the target, a stronger term


def test_zhao_rule_scaled_moving_average_and_episode_length():
    c = BetaController(
        kp=0.001,
        kd=0.002,
        target_return=100.0,
        beta_init=0.2,
        beta_max=0.4,
        rule="zhao",
        episode_length=10,
        ema_coef=0.5,
        return_scale=100.0,
    )
    # Normalised target 1. Each step: 10 * (kp * (ema - 1) + kd * max(0, ema - R)), ema seeded
    # with R1.
    assert c.update(120.0) == pytest.approx(0.2 + 10 * 0.001 * 0.2)
    assert c.reference == pytest.approx(120.0)
    assert c.update(60.0) == pytest.approx(0.202 + 10 * (0.001 * 0.2 + 0.002 * 0.6))
    assert c.reference == pytest.approx(90.0)
    assert c.update(50.0) == pytest.approx(0.216 + 10 * (0.001 * -0.1 + 0.002 * 0.4))
    assert c.update(80.0) == pytest.approx(0.223 + 10 * 0.001 * -0.3)
    assert c.reference == pytest.approx(75.0) and c.last_return == 80.0


def test_zhao_rule_clips_to_zero_and_beta_max():
    c = BetaController(
        kp=1.0,
        kd=0.0,
        target_return=0.0,
        beta_init=0.2,
        beta_max=0.4,
        rule="zhao",
        episode_length=1,
        ema_coef=0.5,
    )
    assert run(c, [10.0, -100.0, -100.0]) == pytest.approx([0.4, 0.4, 0.0])


def test_fixed_rule_never_moves():
    c = BetaController(kp=1.0, kd=1.0, target_return=0.0, beta_init=0.3, rule="fixed")
    assert run(c, [1e6, -1e6, 5.0]) == [0.3, 0.3, 0.3]
    assert c.last_return == 5.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(rule="nonsense"), "rule"),
        (dict(beta_min=0.6, beta_max=0.5, beta_init=0.55), "beta_min"),
        (dict(kp=-1e-5), "kp"),
        (dict(kd=-1e-5), "kd"),
        (dict(beta_init=1.5), "beta_init"),
        (dict(return_scale=0.0), "return_scale"),
        (dict(ema_coef=0.0), "ema_coef"),
    ],
)
def test_invalid_arguments_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BetaController(target_return=0.0, **kwargs)


def test_state_dict_and_pickle_round_trip():
    for config in (
        dict(kp=0.01, kd=0.02, target_return=10.0, rule="zhao", return_scale=5.0),
        dict(kp=0.2, ema_coef=0.3),
    ):
        c = BetaController(**config)
        run(c, [3.0, 12.0, 7.0])
        restored = BetaController(target_return=0.0, rule="paper")
        restored.load_state_dict(c.state_dict())
        unpickled = pickle.loads(pickle.dumps(c))
        for other in (restored, unpickled):
            assert other.state_dict() == c.state_dict()
        assert restored.update(4.0) == unpickled.update(4.0) == c.update(4.0)
        c.reset()
        assert (c.beta, c.last_return, c.n_updates) == (c.beta_init, None, 0)
        assert c.state_dict() == BetaController(**config).state_dict()  # the rule's state too


def test_every_rule_is_one_registered_class_that_cites_its_equation():
    from c2algos.beta import RULE_CLASSES, RULES, BetaRule

    # The project's own rules, in order (a docs example may have registered one more).
    own = ["derived", "relative", "paper", "zhao", "official", "fixed"]
    assert list(RULES)[:6] == list(RULE_CLASSES)[:6] == own
    for name, rule in list(RULE_CLASSES.items())[:6]:
        assert issubclass(rule, BetaRule) and rule.name == name and RULES[name] == rule.summary
        assert "Eq. 1" in rule.__doc__ and f'``"{name}"``' in rule.__doc__
        assert BetaController(rule=name, target_return=0.0).rule == name


class Halving(BetaRule):
    """beta halves after every episode above the last one; it counts the episodes."""

    name = "test-halving"
    summary = "test: beta halves after every improving episode"
    default_gains = (0.5, 0.0)
    state_keys = ("n_seen",)

    def __init__(self, controller):
        super().__init__(controller)
        self.n_seen = 0

    def update(self, episode_return):
        self.n_seen += 1
        last = self.controller.last_return
        if last is not None and episode_return > last:
            return self.controller.beta * self.controller.kp
        return self.controller.beta


@pytest.fixture
def halving_rule():
    """Halving registered for one test, then the registry as it was."""
    from c2algos.beta import RULE_CLASSES, RULES, register_rule

    saved = dict(RULE_CLASSES), dict(RULES)
    register_rule(Halving)
    yield Halving
    for registry, before in zip((RULE_CLASSES, RULES), saved, strict=True):
        registry.clear()
        registry.update(before)


def test_a_registered_rule_is_used_by_the_controller(halving_rule):
    from c2algos.beta import register_rule

    c = BetaController(rule="test-halving", beta_init=0.8)
    assert (c.kp, c.kd) == (0.5, 0.0)  # the rule's default gains
    assert run(c, [1.0, 2.0, 1.5, 3.0]) == [0.8, 0.4, 0.4, 0.2]
    assert c.n_seen == 4 and c.state_dict()["n_seen"] == 4
    restored = pickle.loads(pickle.dumps(c))
    assert restored.state_dict() == c.state_dict() and restored.update(4.0) == 0.1
    c.start_design()  # a rule that does not remember the run forgets everything
    assert (c.beta, c.n_seen, c.last_return) == (0.8, 0, None)
    with pytest.raises(ValueError, match="already registered"):
        register_rule(Halving)


def test_a_registered_rule_is_allowed_by_the_config(halving_rule):
    from c2algos.codesign import RunConfig
    from c2algos.codesign.config import field_docs

    assert "'test-halving'" in field_docs()["beta_rule"]
    config = RunConfig.from_dict({"beta_rule": "test-halving", "beta_init": 0.6})
    controller = config.beta_controller()
    assert controller.rule == "test-halving" and controller.update(0.0) == 0.6
    assert controller.update(1.0) == pytest.approx(0.6 * 0.5)  # the rule's default Kp


def test_a_rule_that_is_not_registered_is_refused_by_the_config():
    from c2algos.codesign import RunConfig

    with pytest.raises(ValueError, match=r"beta_rule = 'test-halving' must be one of \['derived'"):
        RunConfig.from_dict({"beta_rule": "test-halving"})


def test_a_state_of_the_flat_format_loads():
    # The state (and pickle) of 0.3.0 and before: every rule's state keys, whatever the rule.
    c = BetaController()
    run(c, [0.0, 50.0, 100.0])
    c.start_design()
    old = dict(c.state_dict(), reference=None)
    restored = BetaController(rule="relative")
    restored.load_state_dict(old)
    assert restored.state_dict() == c.state_dict() and restored.run_best == 100.0
    unpickled = BetaController.__new__(BetaController)
    unpickled.__setstate__(old)
    assert unpickled.update(90.0) == c.update(90.0)


def make_model(env="Pendulum-v1", **kwargs):
    controller = BetaController(kp=1e-4, kd=2e-4, target_return=-1000.0, rule="paper")
    return AdaptiveBCTD3(
        "MlpPolicy", env, beta_controller=controller, learning_starts=20, **SMALL, **kwargs
    )


def test_learn_with_vector_env_updates_beta_per_finished_episode():
    vec_env = DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1", max_episode_steps=25))] * 2)
    model = make_model(vec_env)
    model.learn(total_timesteps=100)  # 50 steps per sub-env: 2 episodes each
    assert model.beta_controller.n_updates == 4
    # Same returns (Monitor's, in the order episodes finished) through a fresh controller.
    replay = BetaController(kp=1e-4, kd=2e-4, target_return=-1000.0, rule="paper")
    betas = run(replay, [info["r"] for info in model.ep_info_buffer])
    assert model.beta == pytest.approx(betas[-1], abs=1e-6)
    assert model.beta != 0.4
    assert model.logger.name_to_value["train/beta"] == pytest.approx(model.beta)


def test_on_episode_end_updates_and_logs_beta_and_the_actor_loss_uses_it():
    model = make_model(
        env=None,
        observation_space=gym.spaces.Box(-1, 1, (3,)),
        action_space=gym.spaces.Box(-2, 2, (1,)),
    )
    obs, actions = th.randn(64, 3), th.rand(64, 1) * 2 - 1
    before = model.actor_loss(obs, actions)
    beta = model.on_episode_end(0.0)
    assert beta == pytest.approx(0.4 + 1e-4 * 1000) == model.beta
    assert model.logger.name_to_value["train/beta"] == beta
    after = model.actor_loss(obs, actions)
    th.testing.assert_close(after.loss - before.loss, (beta - 0.4) * before.bc_loss)


def test_save_load_restores_controller_and_predictions(tmp_path):
    model = make_model()
    model.learn(total_timesteps=250)
    model.on_episode_end(-10.0)
    model.save(tmp_path / "ind.zip")
    loaded = AdaptiveBCTD3.load(tmp_path / "ind.zip")
    assert loaded.beta_controller.state_dict() == model.beta_controller.state_dict()
    obs = np.random.default_rng(0).uniform(-1, 1, (16, 3)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs)[0], model.predict(obs)[0])
    assert loaded.on_episode_end(-300.0) == model.on_episode_end(-300.0)


def test_defaults_construct_and_learn():
    # Like every SB3 algorithm: no controller to configure (the "derived" rule by default, Eq.
    # 12's data-action Q normaliser).
    model = AdaptiveBCTD3("MlpPolicy", gym.make("Pendulum-v1"))
    assert model.q_normaliser == "data"
    model.learn(1000)  # five 200-step episodes
    assert model.beta_controller.rule == "derived" and model.beta_controller.n_updates == 5
    # One design, none finished: its returns count as far below the target, beta falls.
    assert model.beta < 0.4
    model = AdaptiveBCTD3(
        "MlpPolicy",
        "Pendulum-v1",
        beta_controller=dict(target_return=-200.0, rule="fixed"),
        **SMALL,
    )
    assert model.beta_controller.rule == "fixed"
