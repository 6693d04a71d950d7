"""Every scenario VMAS ships, through the batched env; the observation-layout check."""

import pytest
import torch

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import SCENARIOS, VmasBatch
from rllib_cohet.envs.scenario_probe import probe_scenario, starts_with_state
from rllib_cohet.envs.vmas_batch import VmasConfig

#: Whose agents differ in observation or action size: refused, naming the agents.
CANNOT_RUN = {
    "mpe/simple_adversary": "observation",
    "mpe/simple_crypto": "observation",
    "mpe/simple_push": "observation",
    "mpe/simple_speaker_listener": "observation",
    "mpe/simple_tag": "observation",
    "mpe/simple_world_comm": "observation",
    "debug/diff_drive": "action",
    "debug/kinematic_bicycle": "action",
}
#: Whose observation does not start with the agent's own position and velocity (football,
#: road_traffic, mpe/simple_reference: other content first; mpe/simple: velocity first;
#: debug/asym_joint: noisy, obs_noise=0.2 by default; debug/pollock: 1 value), or is only
#: those (give_way, wind_flocking, debug/drone, het_mass, vel_control): whole obs kept.
WHOLE_OBS = {
    "football", "road_traffic", "mpe/simple", "mpe/simple_reference", "debug/asym_joint",
    "debug/pollock", "give_way", "wind_flocking", "debug/drone", "debug/het_mass",
    "debug/vel_control",
}
#: Smaller worlds for the slow ones (sampling's reset integrates a pdf on its grid).
CHEAP_KWARGS = {
    "sampling": {"grid_spacing": 0.25},
    "road_traffic": {"n_agents": 3},
    "debug/pollock": {"n_agents": 3},
}


def test_scenarios_are_vmas_own_lists():
    import vmas

    assert len(SCENARIOS) == len(vmas.scenarios) + len(vmas.mpe_scenarios) + len(
        vmas.debug_scenarios) == 41
    assert {"balance", "give_way", "transport", "mpe/simple_spread", "debug/goal"} <= set(
        SCENARIOS)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_every_vmas_scenario_builds_steps_and_truncates(scenario):
    env = {"scenario": scenario, "scenario_kwargs": CHEAP_KWARGS.get(scenario, {}),
           "max_steps": 3}
    config = VmasConfig.from_dict(env)
    if scenario in CANNOT_RUN:
        with pytest.raises(ValueError, match=f"agents differ in {CANNOT_RUN[scenario]}: .*cannot"):
            probe_scenario(config)
        return
    info = probe_scenario(config)
    assert info.layout.state_prefix == (scenario not in WHOLE_OBS)
    ppo = build_ppo_config(scenario, scenario_kwargs=env["scenario_kwargs"],
                           max_steps=3)  # agents and layout from the scenario
    specs = ppo.rl_module_spec.rl_module_specs
    assert sorted(specs) == [f"agent_{k}" for k in range(info.n_agents)]
    assert specs["agent_0"].model_config["obs_layout"]["state_prefix"] == info.layout.state_prefix

    batch = VmasBatch(config, num_envs=2)
    obs = batch.reset(seed=0)
    assert obs.shape == (2, info.n_agents, info.layout.size)
    low, high = torch.as_tensor(batch.action_space.low), torch.as_tensor(batch.action_space.high)
    for step in range(3):
        obs, rewards, terminated, truncated = batch.step(
            (low + 0.7 * (high - low)).expand(2, info.n_agents, -1))
        assert rewards.shape == (2, info.n_agents) and torch.isfinite(rewards).all()
        assert torch.isfinite(obs).all()
        assert (truncated == ((step == 2) & ~terminated)).all()
    pos = info.layout.position(obs)  # the appended noise-free state is the simulator's
    assert torch.equal(pos, torch.stack([a.state.pos for a in batch.agents], dim=1))
    assert batch.reset_done(truncated | terminated).shape == obs.shape and (batch.t == 0).all()


def test_layout_check_on_a_scenario_whose_obs_does_not_start_with_pos_vel():
    """mpe/simple's obs is [vel, landmark - pos]: nothing trimmed, all 4 values are x_i."""
    info = probe_scenario(VmasConfig.from_dict({"scenario": "mpe/simple"}))
    assert (info.layout.state_prefix, info.prefix_match) == (False, False)
    assert info.layout.feature_dim == info.layout.obs_dim == 4
    assert "does not start with each agent's position and velocity" in info.layout_note
    assert info.layout.features(torch.arange(8.0)).tolist() == [0.0, 1.0, 2.0, 3.0]
    nav = probe_scenario(VmasConfig.from_dict({"scenario": "navigation"})).layout
    assert nav.state_prefix and nav.features(torch.arange(22.0)).tolist() == list(
        map(float, range(4, 18)))


def test_layout_check_logs_what_it_found(caplog, monkeypatch):
    from rllib_cohet.envs import scenario_probe

    monkeypatch.setattr(scenario_probe, "_CACHE", {})  # probed afresh: logged
    with caplog.at_level("INFO", logger="rllib_cohet.envs.scenario_probe"):
        probe_scenario(VmasConfig.from_dict({"scenario": "dropout"}))
        probe_scenario(VmasConfig.from_dict({"scenario": "give_way"}))
    lines = [r.getMessage() for r in caplog.records]
    assert any("'dropout'" in m and "node features are the other 3" in m for m in lines)
    assert any("'give_way'" in m and "kept whole" in m for m in lines)


def test_starts_with_state_by_hand():
    p, v = torch.tensor([[0.5, -1.0]]), torch.tensor([[0.25, 0.0]])
    assert starts_with_state(torch.tensor([[0.5, -1.0, 0.25, 0.0, 9.0]]), p, v) == (True, 0.0)
    assert starts_with_state(torch.tensor([[0.25, 0.0, 0.5, -1.0]]), p, v) == (False, 1.0)
    match, err = starts_with_state(torch.tensor([[0.5, -1.0, 0.25, 0.1]]), p, v)  # noisy v
    assert not match and err == pytest.approx(0.1)
    assert starts_with_state(torch.tensor([[0.5]]), p, v) == (False, float("inf"))
