"""The HetGPPO RLModules: joint forward, invariances, decentralised execution, gradients."""

import pytest
import torch
from ray.rllib.core.columns import Columns

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasBatch, VmasConfig

RADIUS = 0.45


@pytest.fixture(scope="module")
def setup():
    """A built HetGPPO MultiRLModule (3 navigation agents) and a batch of real observations."""
    config = build_ppo_config(
        "navigation", "hetgppo", env_config={"scenario_kwargs": {"n_agents": 3}},
        comm_radius=RADIUS, seed=0,
    )
    module = _build(config)
    batch = VmasBatch(VmasConfig(scenario_kwargs={"n_agents": 3}), num_envs=16)
    obs = batch.reset(seed=0)
    return module, batch.layout, obs


def _build(config):
    runner = config.env_runner_cls(config=config)
    spec = config.get_multi_rl_module_spec(spaces=runner.get_spaces(), inference_only=False)
    return spec.build()


def _as_batch(obs):
    return {f"agent_{k}": {Columns.OBS: obs[:, k]} for k in range(obs.shape[1])}


def _outputs(module, obs):
    """(action dist inputs [B, n, 4], values [B, n]) of the joint forward."""
    out = module.forward_train(_as_batch(obs))
    actions = torch.stack([out[a][Columns.ACTION_DIST_INPUTS] for a in module.agent_ids], 1)
    values = torch.stack(
        [module[a].compute_values({}, embeddings=out[a][Columns.EMBEDDINGS])
         for a in module.agent_ids], 1)
    return actions, values


def _shift(layout, obs, delta):
    """Moves every agent by ``delta``: the scenario's own absolute position and ours."""
    obs = obs.clone()
    obs[..., layout.obs_dim : layout.obs_dim + 2] += delta
    obs[..., 0:2] += delta  # (trimmed from x_i, so it must not matter either)
    return obs


def _place(layout, obs, positions):
    """Sets agent k's position to positions[k] in every row."""
    obs = obs.clone()
    for k, p in enumerate(positions):
        obs[:, k, layout.obs_dim : layout.obs_dim + 2] = torch.tensor(p)
    return obs


def test_translation_invariance(setup):
    module, layout, obs = setup
    a, v = _outputs(module, obs)
    a2, v2 = _outputs(module, _shift(layout, obs, torch.tensor([3.0, -7.5])))
    torch.testing.assert_close(a, a2, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(v, v2, atol=1e-5, rtol=1e-5)


def test_agent_out_of_range_stops_influencing_its_former_neighbours(setup):
    module, layout, obs = setup
    near = _place(layout, obs, [(0.0, 0.0), (0.2, 0.0), (0.0, 0.3)])  # all within 0.45
    far = _place(layout, obs, [(0.0, 0.0), (0.2, 0.0), (0.0, 3.0)])  # agent 2 out of range
    perturbed_features = lambda o: torch.cat(  # noqa: E731 - change agent 2's own features
        [o[:, :2], torch.cat([o[:, 2:, :4], o[:, 2:, 4:layout.obs_dim] + 1.0,
                              o[:, 2:, layout.obs_dim:]], -1)], 1)
    a_near, _ = _outputs(module, near)
    a_near2, _ = _outputs(module, perturbed_features(near))
    assert not torch.allclose(a_near[:, 0], a_near2[:, 0])  # in range: agent 2 matters
    a_far, _ = _outputs(module, far)
    a_far2, _ = _outputs(module, perturbed_features(far))
    torch.testing.assert_close(a_far[:, :2], a_far2[:, :2])  # out of range: it does not


def test_batched_forward_equals_per_agent_loop_and_decentralised_execution(setup):
    """Each agent alone, with only its own module and the messages it receives."""
    module, layout, obs = setup
    obs = obs.clone()  # agents scattered in a 0.8 x 0.8 square: some pairs in range, some not
    obs[..., layout.obs_dim : layout.obs_dim + 2] = torch.rand(
        obs.shape[:2] + (2,), generator=torch.Generator().manual_seed(1)) * 0.8
    out = module.forward_inference(_as_batch(obs))
    n = obs.shape[1]
    in_range = []
    for i, aid in enumerate(module.agent_ids):
        agent = module[aid]  # agent i's parameters only
        z_i = agent.embed(obs[:, i])
        others = [j for j in range(n) if j != i]
        # What agent i receives from each other agent j: its message z_j (computed by j's
        # own encoder) and its position and velocity.
        z_j = torch.stack([module[module.agent_ids[j]].embed(obs[:, j]) for j in others], 1)
        p = layout.position(obs)
        v = layout.velocity(obs)
        e_ij = torch.cat([p[:, others] - p[:, i : i + 1], v[:, others] - v[:, i : i + 1]], -1)
        mask = (p[:, others] - p[:, i : i + 1]).norm(dim=-1) <= RADIUS
        in_range.append(mask)
        with torch.no_grad():
            h_i = agent.aggregate(z_i, z_j, e_ij, mask)
            action_inputs = agent.pi(h_i)
        torch.testing.assert_close(action_inputs, out[aid][Columns.ACTION_DIST_INPUTS],
                                   atol=1e-5, rtol=1e-5)
    in_range = torch.stack(in_range)
    assert 0 < int(in_range.sum()) < in_range.numel()  # both neighbours and non-neighbours


def test_gradient_crosses_agents_only_between_neighbours(setup):
    module, layout, obs = setup
    encoder_1 = list(module["agent_1"].omega.parameters())

    def grad_of_agent0_loss_wrt_encoder1(positions):
        module.foreach_module(lambda mid, m: m.zero_grad())
        out = module.forward_train(_as_batch(_place(layout, obs, positions)))
        out["agent_0"][Columns.ACTION_DIST_INPUTS].square().sum().backward()
        return sum(float(p.grad.abs().sum()) for p in encoder_1 if p.grad is not None)

    assert grad_of_agent0_loss_wrt_encoder1([(0.0, 0.0), (0.3, 0.0), (5.0, 5.0)]) > 0
    assert grad_of_agent0_loss_wrt_encoder1([(0.0, 0.0), (3.0, 0.0), (5.0, 5.0)]) == 0


def test_inference_only_module_has_no_value_decoder():
    config = build_ppo_config("navigation", "hetgppo", seed=0)
    runner = config.env_runner_cls(config=config)
    assert not hasattr(runner.module["agent_0"], "vf")
    assert hasattr(runner.module["agent_0"], "pi")


def test_unknown_model_config_key_is_an_error():
    with pytest.raises(ValueError, match=r"Unknown hetgppo model_config keys \['hiden'\]"):
        build_ppo_config("navigation", "hetgppo", model_config={"hiden": (64,)})


def test_bad_comm_radius_is_an_error():
    with pytest.raises(ValueError, match="comm_radius must be > 0"):
        build_ppo_config("navigation", "hetgppo", comm_radius=0)
