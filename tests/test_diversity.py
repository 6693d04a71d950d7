"""System Neural Diversity (rllib_cohet.diversity) on hand-computed values."""

import pytest
import torch

from rllib_cohet.diversity import snd_matrix, system_neural_diversity, wasserstein_gaussian


def t(x):
    return torch.tensor(x, dtype=torch.float64)


def test_wasserstein_by_hand():
    # means differ by (3, 0), stds by (0, 4): sqrt(3^2 + 0 + 0 + 4^2) = sqrt(25) = 5.
    w = wasserstein_gaussian(t([0.0, 0.0]), t([1.0, 1.0]), t([3.0, 0.0]), t([1.0, 5.0]))
    assert w.shape == () and w.item() == 5.0
    # identical distributions: exactly 0.
    assert wasserstein_gaussian(t([0.3, -2.0]), t([0.5, 0.1]), t([0.3, -2.0]),
                                t([0.5, 0.1])).item() == 0.0


def test_wasserstein_broadcasts_over_leading_dims():
    mean_a = t([[[0.0, 0.0]], [[1.0, 0.0]]])  # [2, 1, 2]
    mean_b = t([[0.0, 0.0], [4.0, 0.0], [1.0, 3.0]])  # [3, 2]
    std = t([1.0, 1.0])  # [2]
    w = wasserstein_gaussian(mean_a, std, mean_b, std)
    assert w.shape == (2, 3)
    # row 0 (a at 0,0): 0, 4, sqrt(1 + 9); row 1 (a at 1,0): 1, 3, 3.
    torch.testing.assert_close(w, t([[0.0, 4.0, 10.0 ** 0.5], [1.0, 3.0, 3.0]]))


def test_snd_by_hand():
    # B = 1, n = 3, A = 1: means 0, 3, 0; stds 1, 1, 5.
    # pairs: (0,1) sqrt(9 + 0) = 3; (0,2) sqrt(0 + 16) = 4; (1,2) sqrt(9 + 16) = 5.
    mean, std = t([[[0.0], [3.0], [0.0]]]), t([[[1.0], [1.0], [5.0]]])
    snd = system_neural_diversity(mean, std)
    assert snd.shape == () and snd.item() == pytest.approx(4.0)  # (3 + 4 + 5) / 3
    torch.testing.assert_close(snd_matrix(mean, std),
                               t([[0.0, 3.0, 4.0], [3.0, 0.0, 5.0], [4.0, 5.0, 0.0]]))
    # A second sample where all agents agree: each pair's mean over B halves: SND 4 / 2 = 2.
    mean2 = torch.cat([mean, t([[[1.0], [1.0], [1.0]]])])
    std2 = torch.cat([std, t([[[2.0], [2.0], [2.0]]])])
    assert system_neural_diversity(mean2, std2).item() == pytest.approx(2.0)
    torch.testing.assert_close(snd_matrix(mean2, std2), snd_matrix(mean, std) / 2)


def test_snd_special_cases():
    g = torch.Generator().manual_seed(0)
    one = torch.randn(5, 1, 2, generator=g)
    assert system_neural_diversity(one, one.abs()).item() == 0.0  # n = 1: no pair
    assert snd_matrix(one, one.abs()).shape == (1, 1)
    same = torch.randn(7, 1, 3, generator=g).expand(7, 4, 3)  # 4 identical agents
    assert system_neural_diversity(same, same.abs() + 0.1).item() == 0.0  # exactly
    assert torch.count_nonzero(snd_matrix(same, same.abs() + 0.1)) == 0
    # one dimension differing: agent 1's mean is 0.5 higher in dim 1 only, on every sample.
    mean = torch.randn(6, 1, 3, generator=g, dtype=torch.float64).repeat(1, 2, 1)
    mean[:, 1, 1] += 0.5
    std = torch.full_like(mean, 0.3)
    assert system_neural_diversity(mean, std).item() == pytest.approx(0.5)
    # B = 1 is allowed: 2 agents, stds 1 and 3 on one dim, means equal: W = 2.
    assert system_neural_diversity(t([[[0.0], [0.0]]]), t([[[1.0], [3.0]]])).item() == 2.0


@pytest.mark.parametrize("mean, std", [
    (torch.zeros(3, 2), torch.zeros(3, 2)),
    (torch.zeros(4, 3, 2), torch.zeros(4, 2, 2)),
    (torch.zeros(0, 3, 2), torch.zeros(0, 3, 2)),
])
def test_snd_shape_errors(mean, std):
    with pytest.raises(ValueError, match=rf"got mean \({', '.join(map(str, mean.shape))}"):
        system_neural_diversity(mean, std)
    with pytest.raises(ValueError, match=r"\[B, n, A\]"):
        snd_matrix(mean, std)


def test_wasserstein_shape_errors():
    with pytest.raises(ValueError, match=r"\(2, 3\).*\(2, 4\).*do not broadcast"):
        wasserstein_gaussian(torch.zeros(2, 3), torch.zeros(2, 3), torch.zeros(2, 4),
                             torch.zeros(2, 4))
    with pytest.raises(ValueError, match="needs"):
        wasserstein_gaussian(torch.tensor(1.0), torch.tensor(1.0), torch.tensor(1.0),
                             torch.tensor(1.0))


# ------------------------------------------------ the swap rule on a real HetGPPO module


@pytest.fixture(scope="module")
def team():
    """A HetGPPO MultiRLModule of 3 navigation agents and observations of 8 envs, agents
    placed within 0.4 of each other (all in range of radius 0.45: every agent gets messages)."""
    from rllib_cohet.config import build_ppo_config
    from rllib_cohet.envs import VmasBatch, VmasConfig

    config = build_ppo_config("navigation", "hetgppo", scenario_kwargs={"n_agents": 3},
                              comm_radius=0.45, seed=0)
    runner = config.env_runner_cls(config=config)
    module = config.get_multi_rl_module_spec(spaces=runner.get_spaces(),
                                             inference_only=False).build()
    batch = VmasBatch(VmasConfig(scenario_kwargs={"n_agents": 3}), num_envs=8)
    layout, obs = batch.layout, batch.reset(seed=0)
    obs = obs.clone()
    obs[..., layout.obs_dim : layout.obs_dim + 2] = torch.rand(
        obs.shape[:2] + (2,), generator=torch.Generator().manual_seed(1)) * 0.28
    return module, obs


def _copy_agent(module, src, dst):
    module[dst].load_state_dict(module[src].state_dict())


def test_swap_rule_diagonal_is_the_team_forward(team):
    from ray.rllib.core.columns import Columns

    from rllib_cohet.diversity import hetgppo_action_samples

    module, obs = team
    with torch.no_grad():
        mean, std = hetgppo_action_samples(module, obs)
        out = module.forward_inference({a: {Columns.OBS: obs[:, k]}
                                        for k, a in enumerate(module.agent_ids)})
    b, n = obs.shape[:2]
    assert mean.shape == std.shape == (b * n, n, 2)
    for k, aid in enumerate(module.agent_ids):  # policy k in its own place k
        own = out[aid][Columns.ACTION_DIST_INPUTS]
        torch.testing.assert_close(mean[k::n, k], own[:, :2], atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(std[k::n, k].log(), own[:, 2:], atol=1e-6, rtol=1e-5)


def test_swap_rule_identical_agents_zero_then_grows_with_a_perturbation(team):
    from rllib_cohet.diversity import hetgppo_action_samples

    module, obs = team
    saved = {a: {k: v.clone() for k, v in module[a].state_dict().items()}
             for a in module.agent_ids}
    try:
        for aid in module.agent_ids[1:]:
            _copy_agent(module, module.agent_ids[0], aid)
        with torch.no_grad():
            assert system_neural_diversity(*hetgppo_action_samples(module, obs)).item() == 0.0
            last = module["agent_1"].pi[-1]  # agent 1's output layer (Omega_1's last Linear)
            base = last.weight.clone()
            values = []
            for scale in (0.01, 0.1, 1.0):
                last.weight.copy_(base + scale * torch.ones_like(base))
                mean, std = hetgppo_action_samples(module, obs)
                values.append(system_neural_diversity(mean, std).item())
                m = snd_matrix(mean, std)
                assert m[0, 2].item() == 0.0 and m[0, 1].item() > 0.0  # only agent 1 differs
        assert 0.0 < values[0] < values[1] < values[2], values
    finally:
        for a, state in saved.items():
            module[a].load_state_dict(state)
