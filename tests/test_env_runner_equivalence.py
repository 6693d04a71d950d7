"""The batched VmasEnvRunner against RLlib's stock MultiAgentEnvRunner (the reference path)."""

import numpy as np
import pytest
import torch
from ray.rllib.core.columns import Columns

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasBatch, VmasConfig
from rllib_cohet.envs.vmas_env_runner import VmasEnvRunner

ENV = {"max_steps": 5}


def _runner(kind, num_envs=1, scenario="navigation"):
    config = build_ppo_config(
        scenario,
        **ENV,
        env_runner=kind,
        num_envs_per_env_runner=num_envs,
        seed=11,
    )
    return config.env_runner_cls(config=config)


def _transitions(episodes, agent_id):
    """Per-agent (obs, action, reward, next_obs, terminated, truncated) rows in time order."""
    rows = []
    for ep in episodes:
        sa = ep.agent_episodes[agent_id]
        obs = sa.get_observations()
        for t in range(len(sa)):
            last = t == len(sa) - 1
            rows.append(
                (obs[t], sa.get_actions()[t], sa.get_rewards()[t], obs[t + 1],
                 last and sa.is_terminated, last and sa.is_truncated)
            )
    return rows


@pytest.mark.parametrize("scenario", ["navigation", "mpe/simple_spread"])
def test_fast_path_matches_stock_path_transition_for_transition(scenario):
    stock, fast = _runner("stock", scenario=scenario), _runner("batched", scenario=scenario)
    fast.set_state(stock.get_state())  # same module weights
    # 12 deterministic steps with 5-step episodes: two truncations and resets in between,
    # then 4 more steps continuing the running episode. (VMAS draws resets from one
    # process-wide RNG, so each runner does all its sampling before the other starts.)
    stock_eps = stock.sample(num_timesteps=12, explore=False)
    more_stock = stock.sample(num_timesteps=4, explore=False)
    fast_eps = fast.sample(num_timesteps=12, explore=False)
    more_fast = fast.sample(num_timesteps=4, explore=False)
    assert [len(e) for e in fast_eps] == [len(e) for e in stock_eps] == [5, 5, 2]
    assert [e.is_truncated for e in fast_eps] == [True, True, False]
    for aid in stock_eps[0].agent_episodes:
        ref, got = _transitions(stock_eps, aid), _transitions(fast_eps, aid)
        assert len(ref) == len(got) == 12
        for r, g in zip(ref, got, strict=True):
            for x, y in zip(r, g, strict=True):
                np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-6)
    # The episodes continue across sample() calls the same way.
    assert more_fast[0].id_ == fast_eps[-1].id_
    assert more_fast[0].env_t_started == more_stock[0].env_t_started == 2
    a = _transitions(more_stock, "agent_0")
    b = _transitions(more_fast, "agent_0")
    for r, g in zip(a, b, strict=True):
        np.testing.assert_allclose(r[0], g[0], rtol=1e-6, atol=1e-6)


def test_batched_episodes_replay_on_vmas():
    """Every (sub-env, agent) chunk of a 4-env rollout is what VMAS gives for those actions."""
    fast = _runner("batched", num_envs=4)
    episodes = fast.sample(num_timesteps=4 * 12, explore=True)
    # 4 envs x (two done 5-step episodes + one running 2-step chunk)
    assert len(episodes) == 12 and sorted({len(e) for e in episodes}) == [2, 5]
    per_env = [episodes[3 * e : 3 * e + 3] for e in range(4)]
    aids = fast.env.agents
    actions = torch.stack(
        [torch.stack([torch.as_tensor(np.concatenate([ep.agent_episodes[a].get_actions()
                                                      for ep in eps])) for a in aids])
         for eps in per_env]
    )  # [N, n, T, A]
    replay = VmasBatch(VmasConfig(scenario="navigation", max_steps=5), num_envs=4)
    obs = replay.reset(seed=11)
    for t in range(12):
        k, i = divmod(t, 5)
        for e, eps in enumerate(per_env):
            for j, aid in enumerate(aids):
                np.testing.assert_allclose(eps[k].agent_episodes[aid].get_observations()[i],
                                           obs[e, j].numpy(), atol=1e-6)
        a_env = actions[:, :, t].clamp(-1, 1)
        obs, rewards, _, truncated = replay.step(a_env)
        for e, eps in enumerate(per_env):
            for j, aid in enumerate(aids):
                assert eps[k].agent_episodes[aid].get_rewards()[i] == pytest.approx(
                    float(rewards[e, j]), abs=1e-6)
        if truncated.any():
            obs = replay.reset_done(truncated)


def test_inference_takes_the_mean_and_exploration_samples():
    fast = _runner("batched", num_envs=8)
    for explore in (False, True):
        (ep, *_) = fast.sample(num_timesteps=16, explore=explore, force_reset=True)
        sa = ep.agent_episodes["agent_0"]
        mean = sa.get_extra_model_outputs(Columns.ACTION_DIST_INPUTS)[:, :2]
        assert np.allclose(sa.get_actions(), mean) == (not explore)
        logp = sa.get_extra_model_outputs(Columns.ACTION_LOGP)
        assert np.isfinite(logp).all()
    assert logp.shape == (2,)  # one log-likelihood per sampled action


def test_metrics_match_the_episodes():
    fast = _runner("batched", num_envs=3)
    episodes = fast.sample(num_timesteps=3 * 11, explore=True)
    metrics = fast.get_metrics()  # RLlib Stats objects; float() reads their value
    done = [e for e in episodes if e.is_done]
    assert len(done) == 6
    team = np.mean([e.get_return() for e in done])
    assert float(metrics["episode_return_mean"]) == pytest.approx(team, rel=1e-5)
    assert float(metrics["team_episode_return_mean"]) == pytest.approx(team, rel=1e-5)
    assert float(metrics["agent_mean_episode_return_mean"]) == pytest.approx(team / 4, rel=1e-5)
    per_agent = np.mean([e.agent_episodes["agent_2"].get_return() for e in done])
    agent_2 = float(metrics["agent_episode_returns_mean"]["agent_2"])
    assert agent_2 == pytest.approx(per_agent, rel=1e-5)
    assert float(metrics["episode_len_mean"]) == 5
    assert float(metrics["num_env_steps_sampled"]) == 33
    assert float(metrics["num_episodes"]) == 6


def test_num_episodes_mode_returns_complete_episodes():
    fast = _runner("batched", num_envs=2)
    episodes = fast.sample(num_episodes=3, explore=False)
    assert len(episodes) >= 3 and all(e.is_done and len(e) == 5 for e in episodes)


def test_custom_connectors_are_refused():
    config = build_ppo_config(**ENV).env_runners(
        env_to_module_connector=lambda env, spaces, device: [])
    with pytest.raises(ValueError, match="runs no env-to-module"):
        VmasEnvRunner(config=config)
