"""All six paper scenarios through the adapter; scenario and kwarg validation.

Every other VMAS scenario, and users' classes: tests/test_every_scenario.py and
tests/test_any_task_training.py.
"""

import numpy as np
import pytest
from ray.rllib.utils.pre_checks.env import check_multiagent_environments

from rllib_cohet.envs import SCENARIOS, VmasConfig, VmasMultiAgentEnv
from rllib_cohet.envs.scenario_probe import probe_scenario
from rllib_cohet.envs.scenarios import check_scenario_kwargs, valid_scenario_kwargs

# Default agent counts and scenario obs sizes of VMAS 1.5.2 (docs/design.md).
EXPECTED = {
    "flocking": (4, 18),
    "navigation": (4, 18),
    "reverse_transport": (4, 10),
    "sampling": (3, 24),
    "joint_passage": (2, 10),
    "mpe/simple_spread": (3, 14),
}


def _n_agents(scenario, **kwargs):
    return probe_scenario(VmasConfig(scenario=scenario, scenario_kwargs=kwargs)).n_agents


def test_every_paper_scenario_is_a_vmas_scenario_and_its_agents_come_from_it():
    assert set(EXPECTED) <= set(SCENARIOS)  # the paper's six scenarios
    counts = {s: _n_agents(s) for s in EXPECTED if s != "sampling"}  # sampling: slow
    assert counts == {s: n for s, (n, _) in EXPECTED.items() if s != "sampling"}
    assert _n_agents("navigation", n_agents=7) == 7


@pytest.mark.parametrize("scenario", sorted(EXPECTED))
def test_scenario_constructs_steps_and_truncates(scenario):
    n_agents, obs_dim = EXPECTED[scenario]
    env = VmasMultiAgentEnv({"scenario": scenario, "max_steps": 3})
    check_multiagent_environments(env)
    assert env.agents == [f"agent_{k}" for k in range(n_agents)]
    # scenario obs + noise-free position (2) + velocity (2)
    assert env.observation_spaces["agent_0"].shape == (obs_dim + 4,)
    assert env.action_spaces["agent_0"].shape == (2,)
    obs, _ = env.reset(seed=0)
    assert set(obs) == set(env.agents)
    for step in range(3):
        actions = {aid: np.full(2, 0.5, np.float32) for aid in env.agents}
        obs, rewards, terminateds, truncateds, _ = env.step(actions)
        assert set(rewards) == set(env.agents)
        assert all(isinstance(r, float) for r in rewards.values())
        assert truncateds["__all__"] == (step == 2) or terminateds["__all__"]
    # The noise-free position in the observation is the simulator's.
    layout = env.layout
    agent = env.batch.agents[1]
    import torch

    pos = layout.position(torch.as_tensor(obs["agent_1"]))
    vel = layout.velocity(torch.as_tensor(obs["agent_1"]))
    assert torch.allclose(pos, agent.state.pos[0])
    assert torch.allclose(vel, agent.state.vel[0])


@pytest.mark.parametrize("scenario", sorted(EXPECTED))
def test_scenario_renders_off_screen(scenario):
    """What ``rllib render`` draws: one 700 x 700 RGB frame per step, agents in colour."""
    from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig

    batch = VmasBatch(VmasConfig.from_dict({"scenario": scenario}), num_envs=2)
    batch.reset(seed=0)
    frame = batch.env.render(mode="rgb_array", env_index=1)
    assert frame.shape == (700, 700, 3) and frame.dtype == np.uint8
    coloured = (frame.max(axis=2).astype(int) - frame.min(axis=2)) > 40
    assert coloured.mean() > 0.001  # not a blank canvas
    batch.env.viewer.close()


def test_rewards_are_per_agent_exactly_as_vmas_gives_them():
    """Same seed and actions through raw VMAS and through the adapter: identical rewards."""
    import torch
    import vmas

    kwargs = {"shared_rew": False}
    env = VmasMultiAgentEnv(
        {"scenario": "navigation", "scenario_kwargs": kwargs, "heterogeneity": "none"}
    )
    raw = vmas.make_env("navigation", num_envs=1, seed=3, **kwargs)
    env.reset(seed=3)
    raw.seed(3)
    raw.reset()
    for _ in range(4):
        actions = [torch.tensor([[0.7, -0.3]]) * (k + 1) / 4 for k in range(4)]
        _, rewards, *_ = env.step({f"agent_{k}": a[0].numpy() for k, a in enumerate(actions)})
        _, raw_rewards, _, _ = raw.step(actions)
        assert [rewards[f"agent_{k}"] for k in range(4)] == [float(r[0]) for r in raw_rewards]
    assert len(set(rewards.values())) == 4  # really per agent, not one averaged value


def test_unknown_scenario_lists_valid_ones():
    with pytest.raises(ValueError, match=r"Unknown scenario 'navigaton'.*'navigation'.*Valid.*"
                                         r"'wheel'.*package.module:ClassName"):
        VmasMultiAgentEnv({"scenario": "navigaton"})


def test_unknown_scenario_kwarg_is_an_error_with_suggestion():
    with pytest.raises(ValueError, match=r"'n_agnts'.*Did you mean 'n_agents'.*Valid kwargs"):
        VmasMultiAgentEnv({"scenario": "navigation", "scenario_kwargs": {"n_agnts": 3}})


def test_unknown_env_config_key_is_an_error():
    with pytest.raises(ValueError, match=r"max_step"):
        VmasMultiAgentEnv({"scenario": "navigation", "max_step": 10})


def test_valid_kwargs_are_read_from_the_scenario():
    assert "n_agents" in valid_scenario_kwargs("navigation")
    assert "lidar_range" in valid_scenario_kwargs("sampling")
    assert "n_agents" not in valid_scenario_kwargs("joint_passage")  # always two agents
    check_scenario_kwargs("joint_passage", {"mass_ratio": 3})
    # football and road_traffic read their kwargs in a helper make_world calls
    check_scenario_kwargs("football", {"n_blue_agents": 2, "ai_red_agents": False})
    assert "n_agents" in valid_scenario_kwargs("road_traffic")
    assert valid_scenario_kwargs("mpe/simple") == ()  # reads none


def test_scenario_kwargs_reach_vmas():
    env = VmasMultiAgentEnv({"scenario": "navigation", "scenario_kwargs": {"n_agents": 2}})
    assert env.agents == ["agent_0", "agent_1"]
