"""Offline and offline-to-online RL algorithms for C2 co-design, built on stable-baselines3.

* :class:`TD3BC`: the population network, TD3 with the fixed BC term of Eq. 9.
* :class:`AdaptiveBCTD3`: the individual network, TD3 with the adaptive BC term of Eq. 12,
  its weight driven by a :class:`BetaController` (Eq. 13).
* :class:`BCQ`: Batch-Constrained Q-learning, for the "Population-BCQ" ablation.
* :func:`copy_weights`: population -> individual initialisation.
"""

from c2algos.adaptive_bc import AdaptiveBCTD3
from c2algos.bcq import BCQ
from c2algos.beta import BetaController
from c2algos.offline import OfflineMixin, replay_buffer_from_dataset
from c2algos.td3bc import TD3BC, BCRegularisedTD3, td3bc_actor_loss
from c2algos.weights import copy_weights

__all__ = [
    "BCQ",
    "TD3BC",
    "AdaptiveBCTD3",
    "BCRegularisedTD3",
    "BetaController",
    "OfflineMixin",
    "copy_weights",
    "replay_buffer_from_dataset",
    "td3bc_actor_loss",
]
