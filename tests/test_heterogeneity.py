"""Per-agent traits reach the VMAS agents, and change the physics."""

import numpy as np
import pytest
import torch

from rllib_cohet.envs import VmasMultiAgentEnv
from rllib_cohet.envs.heterogeneity import PRESETS, agent_traits, resolve_traits


def test_navigation_preset_reaches_the_vmas_agents():
    env = VmasMultiAgentEnv({"scenario": "navigation"})  # heterogeneity="preset" by default
    traits = [agent_traits(a) for a in env.batch.agents]
    assert [t["radius"] for t in traits] == [0.06, 0.08, 0.1, 0.12]
    assert [t["u_multiplier"] for t in traits] == [1.3, 1.1, 0.9, 0.7]
    assert [t["max_speed"] for t in traits] == [1.2, 1.0, 0.8, 0.6]


def test_sampling_preset_sets_lidar_ranges():
    env = VmasMultiAgentEnv({"scenario": "sampling"})
    assert [agent_traits(a)["lidar_range"] for a in env.batch.agents] == [0.1, 0.2, 0.35]


def test_presets_tile_over_more_agents():
    traits = resolve_traits("navigation", "preset", 6)
    assert traits["radius"] == [0.06, 0.08, 0.1, 0.12, 0.06, 0.08]


def test_none_keeps_stock_identical_agents():
    env = VmasMultiAgentEnv({"scenario": "navigation", "heterogeneity": "none"})
    assert {agent_traits(a)["radius"] for a in env.batch.agents} == {0.1}


def test_custom_traits_from_config():
    env = VmasMultiAgentEnv(
        {
            "scenario": "flocking",
            "heterogeneity": {"mass": [1.0, 2.0, 3.0, 4.0], "lidar_range": 0.3},
        }
    )
    traits = [agent_traits(a) for a in env.batch.agents]
    assert [t["mass"] for t in traits] == [1.0, 2.0, 3.0, 4.0]
    assert [t["lidar_range"] for t in traits] == [0.3] * 4


def test_traits_change_the_dynamics():
    """Same force on a light and a heavy agent: the light one moves further; the speed cap holds."""
    env = VmasMultiAgentEnv(
        {
            "scenario": "navigation",
            "scenario_kwargs": {"n_agents": 2, "collisions": False},
            "heterogeneity": {"mass": [1.0, 4.0], "max_speed": [10.0, 0.05]},
        }
    )
    env.reset(seed=0)
    start = [a.state.pos.clone() for a in env.batch.agents]
    for _ in range(5):
        env.step({aid: np.array([1.0, 0.0], np.float32) for aid in env.agents})
    moved = [float((a.state.pos - s).norm()) for a, s in zip(env.batch.agents, start, strict=True)]
    assert moved[0] > 4 * moved[1]
    assert float(env.batch.agents[1].state.vel.norm()) <= 0.05 + 1e-6


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"radiuss": 0.1}, r"Unknown trait 'radiuss'.*Did you mean 'radius'"),
        ({"radius": [0.1, 0.2]}, r"2 values but the scenario has 4 agents"),
        ({"mass": [1.0, -1.0, 1.0, 1.0]}, r"must be > 0"),
        ("presets", r"heterogeneity must be 'preset', 'none' or a dict"),
    ],
)
def test_bad_traits_are_clear_errors(spec, message):
    with pytest.raises(ValueError, match=message):
        VmasMultiAgentEnv({"scenario": "navigation", "heterogeneity": spec})


def test_lidar_range_on_a_scenario_without_lidar_is_an_error():
    with pytest.raises(ValueError, match="has no lidar"):
        VmasMultiAgentEnv({"scenario": "reverse_transport", "heterogeneity": {"lidar_range": 0.2}})


def test_every_preset_applies():
    for scenario in PRESETS:
        if scenario == "sampling":
            continue  # covered above; its world is slow to build
        env = VmasMultiAgentEnv({"scenario": scenario})
        for trait, values in env.batch.traits.items():
            assert [agent_traits(a)[trait] for a in env.batch.agents] == values
        assert torch.isfinite(env.batch.reset(seed=0)).all()
