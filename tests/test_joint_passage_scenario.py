"""JointPassageScenario computes VMAS joint passage's numbers bit for bit, collisions included."""

from __future__ import annotations

import pytest
import torch
import vmas
from vmas.scenarios.joint_passage import Scenario

from rllib_cohet.envs import VmasBatch, VmasConfig
from rllib_cohet.envs.joint_passage_scenario import JointPassageScenario

#: The reference profile's joint passage (configs/reference/base/joint_passage.yaml).
REFERENCE = {
    "fixed_passage": True, "n_passages": 1, "random_start_angle": True,
    "random_goal_angle": True, "pos_shaping_factor": 1, "rot_shaping_factor": 1,
    "collision_reward": -0.06, "energy_reward_coeff": 0, "joint_length": 0.5,
    "observe_joint_angle": True, "asym_package": True, "mass_ratio": 5,
    "mass_position": 0.75, "all_passed_rot": True, "obs_noise": 0.0001,
    "use_controller": False,
}


def _rollout(scenario, kwargs: dict, num_envs: int = 64, steps: int = 40, every: int = 20):
    """Observations, rewards and collision terms of ``steps`` steps of fixed random actions:
    each sub-env's agents push one way (into walls and passage boxes), with noise; all
    sub-envs reset every ``every`` steps. (VMAS's own scenario costs about the same per step
    at 16 sub-envs as at 64, so many sub-envs and few steps keep the test short.)"""
    env = vmas.make_env(scenario, num_envs=num_envs, seed=7, continuous_actions=True, **kwargs)
    actions = torch.Generator().manual_seed(3)
    angle = torch.rand(num_envs, 1, generator=actions) * 2 * torch.pi
    push = torch.cat([angle.cos(), angle.sin()], 1)
    out = []
    for step in range(steps):
        u = [(push + 0.5 * torch.randn(num_envs, 2, generator=actions)).clamp(-1, 1)
             for _ in env.agents]
        obs, rews, _, _ = env.step(u)
        out.append((torch.stack(obs), torch.stack(rews), env.scenario.collision_rew.clone()))
        if step % every == every - 1:
            env.reset()
    return out


@pytest.mark.parametrize("kwargs", [
    REFERENCE,
    {**REFERENCE, "asym_package": False},  # no mass: 2 spheres
    {**REFERENCE, "fixed_passage": False, "n_passages": 2, "collision_reward": -1.0},
], ids=["reference", "no_mass", "random_passages"])
def test_numbers_are_vmas_own_bit_for_bit(kwargs):
    theirs = _rollout(Scenario(), kwargs)
    ours = _rollout(JointPassageScenario(), kwargs)
    for step, (a, b) in enumerate(zip(theirs, ours, strict=True)):
        for what, x, y in zip(("observations", "rewards", "collision_rew"), a, b, strict=True):
            assert torch.equal(x, y), f"step {step}: {what} differ"
    collision = torch.stack([c for _, _, c in theirs])
    # The comparison covers collisions, several at once in one sub-env among them.
    c = kwargs["collision_reward"]
    assert (collision != 0).sum() >= 100
    assert (collision < 1.5 * c).any(), "no sub-env had two collisions at once"


def test_counts_pairs_hand_placed():
    """Agent 0 inside a passage box, agent 1 and the mass far from everything: 1 pair;
    then agent 1 on the bottom wall as well: 2 pairs."""
    env = vmas.make_env(JointPassageScenario(), num_envs=2, seed=0, continuous_actions=True,
                        **{**REFERENCE, "random_start_angle": False})
    env.step([torch.zeros(2, 2) for _ in env.agents])  # actions exist (the energy term)
    sc = env.scenario
    box = next(p for p in sc.passages if p.collide)
    far = torch.tensor([[0.0, -0.5], [0.0, -0.5]])
    for entity, pos in ((sc.world.agents[0], box.state.pos), (sc.world.agents[1], far),
                        (sc.mass, far)):
        entity.state.pos = pos.clone()
    sc.joint.landmark.state.pos = far.clone()
    sc.joint.landmark.state.rot = torch.zeros(2, 1)
    assert sc.collision_counts().tolist() == [1, 1]
    bottom = min(sc.walls, key=lambda w: float(w.state.pos[0, 1]))
    sc.world.agents[1].state.pos = torch.tensor([[0.0, float(bottom.state.pos[0, 1])]] * 2)
    assert sc.collision_counts().tolist() == [2, 2]
    rew = sc.reward(sc.world.agents[0])
    assert torch.equal(sc.collision_rew, torch.full((2,), -0.06) + -0.06)
    assert torch.equal(rew, sc.pos_rew + sc.rot_rew + sc.collision_rew + sc.energy_rew)


def test_vmas_batch_builds_it_for_joint_passage_only():
    jp = VmasBatch(VmasConfig(scenario="joint_passage"), 2)
    nav = VmasBatch(VmasConfig(scenario="navigation"), 2)
    assert type(jp.env.scenario) is JointPassageScenario
    assert type(nav.env.scenario).__module__ == "vmas.scenarios.navigation"
