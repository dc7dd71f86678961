"""The tiny budget of the tests that run the co-design loop end to end."""

from c2bench import resolve_config

# A few hundred env steps and gradient steps per run: checks the pipeline, not learning.
TINY = {
    "episode_length": 40,
    "design_iterations": 3,
    "n_initial_designs": 1,
    "initial_episodes": 2,
    "episodes_per_design": 2,
    "ind_updates_per_episode": 20,
    "pop_updates_per_episode": 20,
    "batch_size": 32,
    "net_arch": [32, 32],
    "search_random_steps": 4,
    "search_bo_steps": 2,
    "surrogate_states": 8,
    "pso_particles": 10,
    "pso_iterations": 5,
    "eval_episodes": 1,
}


def tiny_config(env_id="C2HalfCheetah-v0", method="c2", seed=0, **extra):
    return resolve_config(env_id, method, "smoke", seed, "cpu", {**TINY, **extra})
