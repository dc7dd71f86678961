"""The surrogate probe: does a run's Q-surrogate rank designs it was not trained on?

C2's claim rests on its TD3+BC population giving a better surrogate (Eq. 10) for unseen designs
than a TD3 population does. The probe asks that directly. After every design iteration it takes
a fixed set of held-out probe designs (:func:`probe_designs`: drawn uniformly from the design
box once per env id, from a fixed seed, so every method and seed of an env sees the same ones)
and records, for each:

* ``score``: the run's own surrogate of the design (``QSurrogate`` of the network that scores
  designs, on ``surrogate_states`` initial states drawn from D_init);
* ``return`` and ``discounted_return``: one deterministic episode of that same network's policy
  on the design, zero-shot (no training), and its return discounted with the run's ``gamma``
  from the episode's start state. D_init holds episodes' start states, so the discounted
  return is what the score estimates: ``score - discounted_return`` is the surrogate's
  overestimation.

A report then gives per iteration the Spearman correlation between scores and zero-shot
returns (does the surrogate rank the designs?) and the mean overestimation.

The probe must not change the run: it draws from no stream the run uses. Its states come from
a generator of its own seed, its episodes run on envs of its own with fixed reset seeds, and
its policy acts deterministically (no torch draws; SB3's ``predict`` without its per-step
eval-mode walk, :func:`c2algos._sb3.predict_actions`). A run with and without it writes the same
designs and episodes. The episodes of all probe designs step in lockstep, so the policy runs
one batched forward pass per step.

Cost of 16 probe designs per iteration at the ``tenth`` profile (``probe.jsonl``'s ``seconds``
and ``benchmarks/iteration_cost.py``, a 2-core AMD EPYC beside a 2-run sweep): 1.5-5 s on
C2HalfCheetah-v0 (about 1 min of a 40-58 min run), 9 s on C2Ant-v0, 14-40 s on C2Quadruped-v0
(PyBullet; 6-9 % of a run).
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

from c2algos._sb3 import predict_actions
from c2algos.codesign.records import ProbeDesign, ProbeRecord
from c2algos.codesign.surrogate import QSurrogate

__all__ = ["SurrogateProbe", "probe_designs"]

# Key of every seed the probe derives: no stream of the run is derived from it.
PROBE_KEY = 0x9E0BE


def probe_designs(env_id: str, low: np.ndarray, high: np.ndarray, n: int) -> np.ndarray:
    """The ``n`` held-out probe designs of an env: uniform in ``[low, high]``, from a seed that
    depends on the env id only (``module:Id`` ids as ``Id``)."""
    name = env_id.rsplit(":", 1)[-1]
    rng = np.random.default_rng([PROBE_KEY, zlib.crc32(name.encode())])
    return rng.uniform(low, high, size=(n, len(low)))


class SurrogateProbe:
    """Scores the probe designs with a run's surrogate and tries them zero-shot.

    Args:
        designs: ``[K, d]`` probe designs (:func:`probe_designs`).
        make_env: builds one env of the run (the run's id, kwargs and episode length); called
            ``K`` times, on first use.
        gamma: discount of the realised return.
        n_states: initial states per surrogate score (the run's ``surrogate_states``).
        seed: the run's seed (the probe's draws of initial states derive from it and
            :data:`PROBE_KEY`).
    """

    def __init__(
        self,
        designs: np.ndarray,
        make_env: Callable[[], gym.Env],
        gamma: float,
        n_states: int,
        seed: int,
    ) -> None:
        self.designs = np.asarray(designs, dtype=np.float64)
        self.make_env = make_env
        self.gamma = float(gamma)
        self.n_states = int(n_states)
        self.seed = int(seed)
        self.envs: list[gym.Env] = []

    def measure(
        self,
        model: BaseAlgorithm,
        initial_states: Callable[[int, np.random.Generator], np.ndarray | th.Tensor],
        morph_slice: slice,
        iteration: int,
    ) -> ProbeRecord:
        """One probe record: every probe design's score, zero-shot return and discounted return.

        Args:
            model: the network that scores designs (``ConcurrentTrainer.surrogate_model``).
            initial_states: draws ``n`` states from D_init with a generator
                (``StateBuffer.sample_tensor``, or ``StateBuffer.sample``).
            morph_slice: where the design sits in the observation.
            iteration: the design iteration just finished.
        """
        start = time.perf_counter()
        rng = np.random.default_rng([PROBE_KEY, self.seed, iteration])
        surrogate = QSurrogate(model, initial_states(self.n_states, rng), morph_slice)
        scores = surrogate(self.designs)
        returns, discounted = self._rollouts(model)
        return ProbeRecord(
            iteration=iteration,
            designs=[
                ProbeDesign(
                    morph=morph.tolist(),
                    score=float(score),
                    return_=float(ret),
                    discounted_return=float(disc),
                )
                for morph, score, ret, disc in zip(
                    self.designs, scores, returns, discounted, strict=True
                )
            ],
            seconds=time.perf_counter() - start,
        )

    def _rollouts(self, model: BaseAlgorithm) -> tuple[np.ndarray, np.ndarray]:
        """One deterministic episode per probe design, all stepped together."""
        if not self.envs:
            self.envs = [self.make_env() for _ in self.designs]
            for env, morph in zip(self.envs, self.designs, strict=True):
                env.unwrapped.set_morph(morph)
        k = len(self.envs)
        obs = np.stack(
            [env.reset(seed=PROBE_KEY + i)[0] for i, env in enumerate(self.envs)]
        ).astype(np.float32)
        returns, discounted = np.zeros(k), np.zeros(k)
        running = np.ones(k, dtype=bool)
        discount = 1.0
        model.policy.set_training_mode(False)  # once: predict_actions does not walk the modules
        while running.any():
            actions = predict_actions(model.policy, obs, deterministic=True)
            for i in np.flatnonzero(running):
                next_obs, reward, terminated, truncated, _ = self.envs[i].step(actions[i])
                returns[i] += reward
                discounted[i] += discount * reward
                obs[i] = next_obs
                running[i] = not (terminated or truncated)
            discount *= self.gamma
        return returns, discounted

    def close(self) -> None:
        for env in self.envs:
            env.close()
        self.envs = []
