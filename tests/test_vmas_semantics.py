"""``environment.vmas_semantics``: VMAS 1.2.x's numbers on VMAS 1.5, checked on constructed states.

The expected values are worked out by hand from what VMAS 1.2.x computes
(``rllib_cohet/envs/vmas_semantics.py``); the same states were run under VMAS 1.2.11 itself
when this was written and gave the same numbers.
"""

from __future__ import annotations

import math

import pytest
import torch
import vmas

from rllib_cohet.envs.scenarios import scenario_to_build
from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig
from rllib_cohet.settings import EnvSettings, ExperimentError, RunSettings

#: The reference profile's joint passage, with a horizontal rod at the start.
JOINT_PASSAGE = dict(fixed_passage=True, n_passages=1, random_start_angle=False,
                     collision_reward=-0.06, joint_length=0.5, asym_package=True,
                     mass_ratio=5, mass_position=0.75, obs_noise=0.0)


def make(name: str, semantics: str, num_envs: int = 1, **kwargs):
    env = vmas.make_env(scenario_to_build(name, semantics), num_envs=num_envs, seed=0,
                        continuous_actions=True, **kwargs)
    env.reset()
    return env


@pytest.mark.parametrize("semantics", ["1.5", "1.2"])
def test_joint_passage_counts_a_wall_contact_once_per_passage_box_under_1_2(semantics):
    env = make("joint_passage", semantics, num_envs=2, **JOINT_PASSAGE)
    scenario, first = env.scenario, env.agents[0]
    # Sub-env 0: agent 0's surface 0.002 from the right wall (the wall line is at x = 1 + r;
    # a contact is a distance <= 0.005); sub-env 1: the same layout 0.2 further left.
    # The rod is horizontal at y = -0.5, far from the passage boxes at y = 0.
    target = torch.tensor([[1 - 0.002, -0.5], [1 - 0.202, -0.5]])
    delta = target - first.state.pos
    for entity in [*env.agents, scenario.joint.landmark, scenario.mass]:
        entity.set_pos(entity.state.pos + delta, batch_index=None)
    for agent in env.agents:
        agent.action.u = torch.zeros(2, 2)
    scenario.reward(first)
    n_boxes = len(scenario.passages)
    assert n_boxes == 14  # int((2 + 2 * 0.03333) // 0.1476), the open box included
    per_contact = -0.06 * (n_boxes if semantics == "1.2" else 1)
    assert scenario.collision_rew.tolist() == pytest.approx([per_contact, 0.0], abs=1e-6)


@pytest.mark.parametrize("semantics", ["1.5", "1.2"])
def test_reverse_transport_package_mass_and_world_under_1_2(semantics):
    config = VmasConfig.from_dict({
        "scenario": "reverse_transport", "vmas_semantics": semantics, "seed": 0,
        "heterogeneity": "none",
        "scenario_kwargs": {"n_agents": 3, "package_width": 1.0, "package_length": 0.5,
                            "package_mass": 1}})
    batch = VmasBatch(config, num_envs=2)
    world, package = batch.env.world, batch.env.scenario.package
    mass, substeps, force = (50.0, 1, 100.0) if semantics == "1.2" else (1.0, 5, 500.0)
    assert package.mass == mass
    assert (world._substeps, world._collision_force) == (substeps, force)
    assert world._sub_dt == pytest.approx(0.1 / substeps)
    # the physics follows: 3 agents pushing +x for 10 steps; VMAS 1.2.11 itself moved the
    # package 0.0025011 from this state (and VMAS 1.5.2, package_mass 1: 0.054721)
    package.set_pos(torch.zeros(2, 2), batch_index=None)
    package.set_vel(torch.zeros(2, 2), batch_index=None)
    for k, agent in enumerate(batch.agents):
        agent.set_pos(torch.tensor([[0.2 + 0.1 * k, 0.0]] * 2), batch_index=None)
        agent.set_vel(torch.zeros(2, 2), batch_index=None)
    for _ in range(10):
        batch.step(torch.tensor([1.0, 0.0]).expand(2, 3, 2))
    moved = package.state.pos[:, 0].tolist()
    assert moved == pytest.approx([0.0025011 if semantics == "1.2" else 0.054721] * 2, rel=1e-4)


#: Agents 0 and 1 overlap (0.05 apart, radius 0.15 each); agent 2 touches nobody.
AGENTS = [(0.0, 0.0), (0.05, 0.0), (0.5, 0.5)]
LANDMARKS = [(0.1, 0.2), (-0.3, 0.4), (0.6, -0.7)]


@pytest.mark.parametrize("semantics", ["1.5", "1.2"])
def test_simple_spread_per_agent_reward_is_1_2_11s_under_1_2(semantics):
    env = make("mpe/simple_spread", semantics, n_agents=3, obs_agents=True)
    for entity, p in [*zip(env.agents, AGENTS, strict=True),
                      *zip(env.world.landmarks, LANDMARKS, strict=True)]:
        entity.set_pos(torch.tensor([p]), batch_index=None)
    rewards = [float(env.scenario.reward(a)[0]) for a in env.agents]
    # the landmark term: minus the closest agent's distance to each landmark, summed
    landmark = -sum(min(math.dist(a, m) for a in AGENTS) for m in LANDMARKS)
    assert landmark == pytest.approx(-1.5963800, abs=1e-6)
    per_agent_1_2 = [landmark - 1, landmark - 1, landmark]  # -1 per other agent overlapping
    expected = per_agent_1_2 if semantics == "1.2" else [sum(per_agent_1_2)] * 3
    assert rewards == pytest.approx(expected, abs=1e-5)


def test_1_2_for_another_scenario_is_an_error_naming_the_three():
    for make_settings in (
        lambda: EnvSettings(scenario="navigation", vmas_semantics="1.2"),
        lambda: RunSettings.create("flocking", environment={"vmas_semantics": "1.2"}),
        lambda: VmasConfig.from_dict({"scenario": "sampling", "vmas_semantics": "1.2"}),
    ):
        with pytest.raises(ExperimentError, match=r"vmas_semantics '1.2' is defined for "
                           r"\['joint_passage', 'reverse_transport', 'mpe/simple_spread'\]"):
            make_settings()
    with pytest.raises(ExperimentError, match=r"a quoted string \(\"1.2\", not 1.2\)"):
        RunSettings.create("joint_passage", environment={"vmas_semantics": 1.2})
    with pytest.raises(ExperimentError, match="environment.vmas_semantics must be one of"):
        VmasConfig.from_dict({"scenario": "joint_passage", "vmas_semantics": "1.3"})
    run = RunSettings.create("mpe/simple_spread", environment={"vmas_semantics": "1.2"})
    assert run.environment.env_config()["vmas_semantics"] == "1.2"
    assert EnvSettings().vmas_semantics == "1.5"
