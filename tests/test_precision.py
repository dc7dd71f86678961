"""precision: bf16 autocast with fp32 weights, losses and targets; fused Adam; foreach Polyak."""

import copy
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.utils import polyak_update
from torch import nn

import c2algos.precision as precision
from c2algos import BCQ, SAC, TD3, TD3BC, AdaptiveBCTD3, copy_weights, replay_buffer_from_dataset
from c2algos.precision import (
    PRECISIONS,
    FP32Linear,
    LinearReLU,
    bf16_supported,
    foreach_polyak_update,
    fuse_linear_relu,
    keep_output_layers_fp32,
    resolve_precision,
)

OBS = gym.spaces.Box(-1.0, 1.0, (5,), np.float32)
ACT = gym.spaces.Box(-2.0, 2.0, (2,), np.float32)
NETS = dict(net_arch=[64, 64])
ALGOS = [
    (TD3, dict(policy_kwargs=NETS)),
    (TD3BC, dict(policy_kwargs=NETS)),
    (AdaptiveBCTD3, dict(policy_kwargs=NETS)),
    (SAC, dict(policy_kwargs=NETS)),
    (BCQ, dict(policy_kwargs=dict(net_arch=[64, 64], vae_arch=[64, 64]))),
]
needs_bf16 = pytest.mark.skipif(
    not bf16_supported("cpu"), reason="this CPU has no native bf16 (avx512_bf16 / amx_bf16)"
)


def dataset(n=512, seed=0):
    rng = np.random.default_rng(seed)
    return replay_buffer_from_dataset(
        dict(
            observations=rng.uniform(-1, 1, (n, 5)),
            actions=rng.uniform(-2, 2, (n, 2)),
            rewards=rng.normal(size=n),
            next_observations=rng.uniform(-1, 1, (n, 5)),
            dones=rng.random(n) < 0.1,
        ),
        OBS,
        ACT,
    )


def build(algo, kwargs, prec, seed=0):
    # SB3 writes into policy_kwargs (SAC adds use_sde): every model gets its own copy.
    kwargs = copy.deepcopy(kwargs)
    return algo.from_spaces(OBS, ACT, precision=prec, seed=seed, batch_size=64, **kwargs)


def test_registry_and_validation():
    assert set(PRECISIONS) == {"fp32", "bf16"}
    with pytest.raises(ValueError, match="precision"):
        resolve_precision("fp16", "cpu")
    for algo, kwargs in ALGOS:
        with pytest.raises(ValueError, match="precision"):
            build(algo, kwargs, "half")


def test_bf16_without_hardware_support_warns_and_runs_fp32(monkeypatch):
    monkeypatch.setattr(precision, "_cpu_flags", lambda: frozenset({"avx2"}))
    assert not bf16_supported("cpu")
    with pytest.warns(RuntimeWarning, match="running in fp32"):
        model = build(TD3, dict(policy_kwargs=NETS), "bf16")
    assert model.precision == "bf16" and model.compute_precision == "fp32"
    assert not any(isinstance(m, FP32Linear) for m in model.policy.modules())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert resolve_precision("fp32", "cpu") == "fp32"  # no warning for fp32


@needs_bf16
@pytest.mark.parametrize("algo, kwargs", ALGOS, ids=[a.__name__ for a, _ in ALGOS])
def test_bf16_trains_with_fp32_master_weights_and_outputs(algo, kwargs):
    model = build(algo, kwargs, "bf16")
    assert model.compute_precision == "bf16"
    thin = [m for m in model.policy.modules() if isinstance(m, FP32Linear)]
    hidden = [m for m in model.policy.modules() if isinstance(m, LinearReLU)]
    assert thin and hidden and all(m.out_features == 64 for m in hidden)
    assert all(m.out_features <= 32 for m in thin)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn_offline(dataset(), gradient_steps=6, batch_size=64)
    params = list(model.policy.parameters())
    assert all(p.dtype == th.float32 for p in params)
    assert any(not th.equal(b, p) for b, p in zip(before, params, strict=True))
    for key in ("train/critic_loss", "train/actor_loss"):
        assert np.isfinite(model.logger.name_to_value[key])
    with model.autocast():
        obs = th.rand(8, 5)
        q = model.critic(obs, model.policy_action(obs))
    # Output layers stay fp32 inside autocast: Q-values and actions at full precision.
    assert all(x.dtype == th.float32 for x in q)
    assert model.policy_value(obs).dtype == th.float32


@needs_bf16
@pytest.mark.parametrize("algo, kwargs", ALGOS, ids=[a.__name__ for a, _ in ALGOS])
def test_bf16_and_fp32_agree_on_values_and_updates(algo, kwargs):
    fp32, bf16 = build(algo, kwargs, "fp32"), build(algo, kwargs, "bf16")
    copy_weights(fp32, bf16)
    obs = th.rand(256, 5) * 2 - 1
    values32, values16 = fp32.policy_value(obs), bf16.policy_value(obs)
    assert th.corrcoef(th.stack([values32, values16]))[0, 1] > 0.99
    th.testing.assert_close(values16, values32, atol=0.05 * values32.abs().max().item(), rtol=0)
    # Two gradient steps on the same batches (the TD3 family's actor moves on the second)
    # move the critic and the actor the same way.
    start = [p.detach().clone() for p in fp32.policy.parameters()]
    data = dataset()
    for model in (fp32, bf16):
        th.manual_seed(0)
        np.random.seed(0)
        model.learn_offline(data, gradient_steps=2, batch_size=256)
    names = [name for name, _ in fp32.policy.named_parameters()]
    params = [list(m.policy.parameters()) for m in (fp32, bf16)]
    for part in ("actor", "critic"):
        moved = [i for i, name in enumerate(names) if name.startswith(part)]
        steps = [th.cat([(p[i].detach() - start[i]).flatten() for i in moved]) for p in params]
        assert steps[0].norm() > 0, part
        assert th.nn.functional.cosine_similarity(steps[0], steps[1], dim=0) > 0.95, part


@pytest.mark.parametrize("algo, kwargs", ALGOS, ids=[a.__name__ for a, _ in ALGOS])
def test_precision_is_saved_and_restored(tmp_path, algo, kwargs):
    prec = "bf16" if bf16_supported("cpu") else "fp32"
    model = build(algo, kwargs, prec)
    model.learn_offline(dataset(), gradient_steps=3, batch_size=64)
    model.save(tmp_path / "model.zip")
    loaded = algo.load(tmp_path / "model.zip")
    assert loaded.precision == prec and loaded.compute_precision == prec
    assert any(isinstance(m, FP32Linear) for m in loaded.policy.modules()) == (prec == "bf16")
    obs = th.rand(16, 5)
    th.testing.assert_close(loaded.policy_value(obs), model.policy_value(obs))
    loaded.learn_offline(dataset(), gradient_steps=2, batch_size=64)  # optimisers restored
    assert algo.load(tmp_path / "model.zip", precision="fp32").compute_precision == "fp32"


def test_fused_adam_is_built_but_not_saved():
    model = build(TD3, dict(policy_kwargs=NETS), "fp32")
    for optimizer in (model.actor.optimizer, model.critic.optimizer):
        assert optimizer.defaults["fused"] or optimizer.defaults["foreach"]
    assert "optimizer_kwargs" not in model.policy_kwargs  # the user's kwargs are kept
    mine = build(TD3, dict(policy_kwargs={**NETS, "optimizer_kwargs": {"foreach": False}}), "fp32")
    assert (
        not mine.actor.optimizer.defaults["foreach"] and not mine.actor.optimizer.defaults["fused"]
    )


def test_foreach_polyak_matches_sb3():
    gen = th.Generator().manual_seed(0)
    params = [th.randn(7, 3, generator=gen), th.randn(4, generator=gen)]
    targets = [th.randn(7, 3, generator=gen), th.randn(4, generator=gen)]
    expected = [t.clone() for t in targets]
    polyak_update(params, expected, 0.005)
    foreach_polyak_update(params, targets, 0.005)  # torch._foreach_lerp_: fails loudly if gone
    for got, want in zip(targets, expected, strict=True):
        th.testing.assert_close(got, want)


def test_fp32_td3_steps_like_stock_sb3_td3():
    # The lean train() (fused Adam, foreach Polyak, fp32 targets) must be SB3's TD3 update,
    # up to float rounding: same weights, data and seeds give the same networks after steps
    # that include delayed actor and target updates and target policy smoothing.
    from stable_baselines3 import TD3 as StockTD3
    from stable_baselines3.common.logger import configure

    env = gym.make("Pendulum-v1")
    kwargs = dict(policy_kwargs=NETS, learning_starts=200, seed=3, device="cpu")
    stock, ours = StockTD3("MlpPolicy", env, **kwargs), TD3("MlpPolicy", env, **kwargs)
    stock.learn(200)  # fills the buffer, no gradient step yet
    ours.replay_buffer = copy.deepcopy(stock.replay_buffer)
    ours.policy.load_state_dict(stock.policy.state_dict())
    ours.set_logger(configure(None, []))
    before = copy.deepcopy(stock.policy.state_dict())
    for model in (stock, ours):
        np.random.seed(0)  # replay sampling
        th.manual_seed(0)  # target policy noise
        model.train(gradient_steps=10, batch_size=64)
    got = ours.policy.state_dict()
    for name, want in stock.policy.state_dict().items():
        assert not th.equal(want, before[name]), name  # every network moved
        th.testing.assert_close(got[name], want, rtol=0, atol=1e-5)


def test_model_update_targets_moves_every_target_by_tau():
    model = build(TD3, dict(policy_kwargs=NETS, tau=0.1), "fp32")
    for p in model.critic_target.parameters():
        p.data.zero_()
    online = [p.detach().clone() for p in model.critic.parameters()]
    model.update_targets()
    for target, p in zip(model.critic_target.parameters(), online, strict=True):
        th.testing.assert_close(target.detach(), 0.1 * p)


@needs_bf16
def test_fused_linear_relu_matches_linear_then_relu_in_bf16_inference():
    th.manual_seed(0)
    layer = LinearReLU(23, 256)
    x = th.randn(512, 23)
    with th.inference_mode(), th.autocast("cpu", dtype=th.bfloat16):
        fused = layer(x)
        reference = th.relu(nn.functional.linear(x, layer.weight, layer.bias))
    assert fused.dtype == th.bfloat16 and (fused >= 0).all()
    th.testing.assert_close(fused, reference, rtol=0, atol=0)
    with th.no_grad():  # fp32: the plain linear then ReLU
        th.testing.assert_close(
            layer(x), th.relu(nn.functional.linear(x, layer.weight, layer.bias))
        )


def test_output_layers_and_fused_linear_relu_share_parameters_and_keep_gradients():
    def net():
        th.manual_seed(0)
        return nn.Sequential(
            nn.Linear(5, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, 1)
        )

    plain, lean = net(), net()
    weight = lean[0].weight
    assert fuse_linear_relu(lean) == 2
    assert keep_output_layers_fp32(lean, width=32) == 1
    assert lean[0].weight is weight and isinstance(lean[4], FP32Linear)
    assert isinstance(lean[0], LinearReLU) and isinstance(lean[1], nn.Identity)
    assert lean.state_dict().keys() == plain.state_dict().keys()
    x = th.randn(32, 5)
    for model in (plain, lean):
        model(x).pow(2).mean().backward()
    for a, b in zip(plain.parameters(), lean.parameters(), strict=True):
        th.testing.assert_close(a.grad, b.grad)
