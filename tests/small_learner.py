"""One small real learner and its episodes, for tests that compare two ways of one update."""

from __future__ import annotations

from rllib_cohet.config import build_ppo_config

#: 600 env steps per update (30 sub-envs, 10-step episodes), minibatches of 200, 3 epochs.
SMALL = {"train_batch_size_per_learner": 600, "minibatch_size": 200, "num_epochs": 3}


def sampled_learner(variant: str, **settings):
    """``(algo, learner, episodes)``: ``variant`` on navigation with 3 agents, at ``SMALL``
    (and ``settings``), its local learner, and one sample of episodes from its EnvRunner."""
    algo = build_ppo_config(
        "navigation", variant, **{"max_steps": 10, "scenario_kwargs": {"n_agents": 3}},
        num_envs_per_env_runner=30, **SMALL, **settings, seed=0,
    ).build_algo()
    learner = algo.learner_group._learner
    episodes = algo.env_runner.sample(num_timesteps=SMALL["train_batch_size_per_learner"])
    return algo, learner, episodes
