"""The HetGPPO RLModules: joint forward, invariances, decentralised execution, gradients.

Every Eq. 1 property is checked under the network options (critic, node_velocity,
edge_distance) in four combinations that set each option both ways; the fair IPPO (the same
network, communication off) is checked against HetGPPO at the end.
"""

import dataclasses

import pytest
import torch
from ray.rllib.core.columns import Columns

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasBatch, VmasConfig
from rllib_cohet.nn import edge_features
from rllib_cohet.rl_modules import IPPOAgentModule, IPPOMultiRLModule
from rllib_cohet.settings import (
    ACTIVATIONS,
    HETGPPO_POLICIES,
    ExperimentError,
    HetGPPOSettings,
    RunSettings,
)

RADIUS = 0.45
#: (critic, node_velocity, edge_distance): the default, the authors' and two mixes.
OPTIONS = [("shared", False, False), ("separate", True, True), ("shared", True, False),
           ("separate", False, True)]


def _options_id(options) -> str:
    critic, velocity, distance = options
    return f"{critic}-{'vel' if velocity else 'novel'}-{'dist' if distance else 'nodist'}"


def _model_config(options) -> dict:
    critic, velocity, distance = options
    return {"critic": critic, "node_velocity": velocity, "edge_distance": distance}


def _module(variant="hetgppo", options=OPTIONS[0], n_agents=3):
    config = build_ppo_config(
        "navigation", variant, **{"scenario_kwargs": {"n_agents": n_agents}},
        comm_radius=RADIUS if variant == "hetgppo" else None, seed=0,
        model_config=_model_config(options),
    )
    return _build(config)


@pytest.fixture(scope="module")
def observations():
    """The layout and a batch of real observations of 3 navigation agents in 16 envs."""
    batch = VmasBatch(VmasConfig(scenario_kwargs={"n_agents": 3}), num_envs=16)
    return batch.layout, batch.reset(seed=0)


@pytest.fixture(scope="module", params=OPTIONS, ids=_options_id)
def setup(request, observations):
    """A built HetGPPO MultiRLModule (3 navigation agents) and a batch of real observations."""
    return _module("hetgppo", request.param), *observations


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
        e_ij = edge_features(p[:, others] - p[:, i : i + 1], v[:, others] - v[:, i : i + 1],
                             agent.edge_distance)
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


def test_values_read_the_value_trunk_and_only_the_value_trunk(setup):
    """critic: separate -> the policy loss moves no value parameter and vice versa."""
    module, layout, obs = setup
    agent = module["agent_0"]
    value_only = [n for n, _ in agent.named_parameters() if n.startswith("vf")]
    if agent.critic_mode == "shared":
        assert {n.split(".")[0] for n in value_only} == {"vf"}
        return
    assert {n.split(".")[0] for n in value_only} == {"vf", "vf_omega", "vf_psi", "vf_phi"}

    def touched(loss_of):
        module.foreach_module(lambda mid, m: m.zero_grad(set_to_none=True))
        actions, values = _outputs(module, obs)
        loss_of(actions, values).backward()
        return {f"{aid}.{n}" for aid in module.agent_ids
                for n, p in module[aid].named_parameters()
                if p.grad is not None and p.grad.abs().sum() > 0}

    policy = touched(lambda a, v: a.square().sum())
    value = touched(lambda a, v: v.square().sum())
    assert policy and value and not policy & value
    assert all(n.split(".")[1].startswith("vf") for n in value)
    assert not any(n.split(".")[1].startswith("vf") for n in policy)


def test_node_velocity_keeps_the_scenarios_own_velocity_in_x_i(setup):
    module, layout, obs = setup
    x = module["agent_0"].node_features(obs)
    own = layout.scenario_obs(obs)
    want = own[..., 2:] if module.node_velocity else own[..., 4:]
    assert torch.equal(x, want)  # navigation: o = [p (2), v (2), rest]


@pytest.mark.parametrize("critic", ["shared", "separate"])
def test_inference_only_module_has_no_value_networks(critic):
    config = build_ppo_config("navigation", "hetgppo", seed=0, model_config={"critic": critic})
    runner = config.env_runner_cls(config=config)
    agent = runner.module["agent_0"]
    assert not any(hasattr(agent, a) for a in ("vf", "vf_omega", "vf_psi", "vf_phi"))
    assert hasattr(agent, "pi") and hasattr(agent, "phi")


def test_unknown_model_config_key_is_an_error():
    with pytest.raises(ValueError, match="unknown key policy.model_config.hiden in "
                       "policy.model_config; did you mean policy.model_config.hidden"):
        build_ppo_config("navigation", "hetgppo", model_config={"hiden": (64,)})


@pytest.mark.parametrize(
    ("key", "value", "shown"),
    [("critic", "both", r"model_config.critic must be one of \['shared', 'separate'\], got 'both'"),
     ("node_velocity", "yes", r"model_config.node_velocity must be true or false, got 'yes'"),
     ("edge_distance", 1, r"model_config.edge_distance must be true or false, got 1"),
     ("activation", "sigmoidish", r"model_config.activation must be one of .*'tanh'.*sigmoidish"),
     ("hidden", 128, r"model_config.hidden must be a list of integers >= 1"),
     ("z_dim", 0, r"model_config.z_dim must be an integer >= 1, got 0")],
)
@pytest.mark.parametrize("variant", ["hetgppo", "ippo"])
def test_bad_network_option_is_an_error_naming_the_key(variant, key, value, shown):
    with pytest.raises(ValueError, match=shown):
        build_ppo_config("navigation", variant, model_config={key: value})
    with pytest.raises(ExperimentError, match=shown):  # with the settings: before RLlib builds
        RunSettings.create("navigation", variant, policy={"model_config": {key: value}})


def test_network_options_are_one_settings_section_the_module_reads():
    from rllib_cohet.config import POLICIES
    from rllib_cohet.nn import ACTIVATIONS as BUILT

    assert {name for name, parts in POLICIES.items() if parts.joint} == set(HETGPPO_POLICIES)
    assert set(BUILT) == set(ACTIVATIONS)
    for field in dataclasses.fields(HetGPPOSettings):
        assert field.metadata["source"], f"{field.name} says nowhere where it comes from"
    run = RunSettings.create("navigation", "cohet_team", policy={"model_config": {"z_dim": 8}})
    assert run.network == HetGPPOSettings(z_dim=8) and run.policy.model_config == {"z_dim": 8}
    assert RunSettings.create("navigation", "ippo_mlp").network is None
    # the module reads the given keys, the defaults for the rest, and skips RLlib's own
    read = HetGPPOSettings.from_model_config({"z_dim": 8, "obs_layout": {}, "fcnet_hiddens": []})
    assert read == dataclasses.replace(HetGPPOSettings(), z_dim=8)


# ---------------------------------------------------------------- the fair IPPO


@pytest.mark.parametrize("options", OPTIONS[:2], ids=_options_id)
def test_ippo_is_hetgppo_without_the_message_mlp(options):
    """Same seed and settings: identical parameter shapes apart from phi (and vf_phi)."""
    hetgppo, ippo = _module("hetgppo", options), _module("ippo", options)
    assert isinstance(ippo, IPPOMultiRLModule)
    for aid in hetgppo.agent_ids:
        assert isinstance(ippo[aid], IPPOAgentModule)
        het = {n: p.shape for n, p in hetgppo[aid].named_parameters()}
        ind = {n: p.shape for n, p in ippo[aid].named_parameters()}
        messages = {n for n in het if n.split(".")[0] in ("phi", "vf_phi")}
        assert messages and not messages & set(ind)
        assert {n: s for n, s in het.items() if n not in messages} == ind


def test_ippo_action_ignores_other_agents_while_hetgppo_hears_neighbours(observations):
    layout, obs = observations
    near = _place(layout, obs, [(0.0, 0.0), (0.2, 0.0), (0.0, 0.3)])  # all within 0.45
    changed = near.clone()
    changed[:, 1:, 4 : layout.obs_dim] += 1.0  # agents 1 and 2 see other things
    changed[:, 1:, layout.obs_dim :] += torch.tensor([0.05, -0.05, 0.3, 0.1])  # and move a bit
    for variant, hears in (("ippo", False), ("hetgppo", True)):
        module = _module(variant, OPTIONS[1])
        a, v = _outputs(module, near)
        a2, v2 = _outputs(module, changed)
        assert torch.allclose(a[:, 0], a2[:, 0]) is not hears, variant
        assert torch.allclose(v[:, 0], v2[:, 0]) is not hears, variant
        assert not torch.allclose(a[:, 1], a2[:, 1])  # its own observation changed


def test_bad_comm_radius_is_an_error():
    with pytest.raises(ValueError, match="policy.comm_radius must be a number > 0"):
        build_ppo_config("navigation", "hetgppo", comm_radius=0)
