"""Both IPPOs train through the batched EnvRunner.

``ippo_mlp``: PPO with RLlib's default per-agent modules; ``ippo``: the HetGPPO agent network
with communication off, run jointly (one small iteration on every scenario).
"""

import math

import numpy as np
import pytest
import torch

from rllib_cohet.config import build_ppo_config

SMALL = {"train_batch_size_per_learner": 600, "minibatch_size": 200, "num_epochs": 2, "lr": 1e-3}


def _weights(module):
    return torch.cat([p.detach().flatten().clone() for p in module.parameters()])


@pytest.mark.parametrize("num_env_runners", [0, 1], ids=["local", "remote"])
def test_ippo_mlp_trains_two_iterations_on_navigation(ray_session, num_env_runners):
    config = build_ppo_config(
        "navigation",
        "ippo_mlp",
        max_steps=10,
        num_env_runners=num_env_runners,
        num_envs_per_env_runner=30,
        **SMALL,
        seed=0,
    )
    algo = config.build_algo()
    try:
        learner_module = algo.learner_group._learner.module["agent_0"]
        before = _weights(learner_module)
        results = [algo.train() for _ in range(2)]
        after = _weights(learner_module)
        env_runners = results[-1]["env_runners"]
        assert env_runners["num_env_steps_sampled_lifetime"] == 1200
        # 2 x 20 steps in each of 30 envs with 10-step episodes: 4 episodes per env.
        assert env_runners["episode_len_mean"] == 10
        assert env_runners["num_episodes_lifetime"] == 120
        assert math.isfinite(env_runners["episode_return_mean"])
        assert set(env_runners["agent_episode_returns_mean"]) == {f"agent_{k}" for k in range(4)}
        assert env_runners["team_episode_return_mean"] == pytest.approx(
            env_runners["episode_return_mean"]
        )
        for k in range(4):
            learner = results[-1]["learners"][f"agent_{k}"]
            assert np.isfinite(learner["policy_loss"]) and np.isfinite(learner["vf_loss"])
        assert not torch.allclose(before, after)  # the policies were updated ...
        # ... and the EnvRunners got the new weights (those an inference-only module holds).
        synced = algo.env_runner_group.foreach_env_runner(
            lambda r: r.module["agent_0"].get_state(), local_env_runner=num_env_runners == 0
        )[0]
        trained = learner_module.get_state(inference_only=True)
        assert trained
        for key, value in trained.items():
            np.testing.assert_allclose(np.asarray(synced[key]), np.asarray(value), atol=1e-7)
    finally:
        algo.stop()


SCENARIOS = ["flocking", "navigation", "reverse_transport", "sampling", "joint_passage",
             "mpe/simple_spread"]


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_fair_ippo_trains_one_iteration(ray_session, scenario):
    """The authors' network options (separate critic, velocity, distance) on every scenario."""
    config = build_ppo_config(
        scenario, "ippo", **{"max_steps": 10}, num_envs_per_env_runner=30,
        **{"train_batch_size_per_learner": 300, "minibatch_size": 150, "num_epochs": 1},
        model_config={"critic": "separate", "node_velocity": True, "edge_distance": True},
        seed=0,
    )
    algo = config.build_algo()
    try:
        module = algo.learner_group._learner.module
        before = _weights(module["agent_0"])
        result = algo.train()
        after = _weights(module["agent_0"])
    finally:
        algo.stop()
    runners = result["env_runners"]
    print(f"{scenario}: team return {runners['team_episode_return_mean']:.3f}")
    assert runners["num_env_steps_sampled_lifetime"] == 300
    assert 0 < runners["episode_len_mean"] <= 10  # (reverse_transport may end earlier)
    assert math.isfinite(runners["team_episode_return_mean"])
    for aid, learner in result["learners"].items():
        if aid.startswith("agent_"):
            assert np.isfinite(learner["policy_loss"]) and np.isfinite(learner["vf_loss"])
    assert not torch.allclose(before, after)
