"""Parameter sharing (policy.sharing / policy.groups): real learners, one update each."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from small_learner import SMALL, sampled_learner

from rllib_cohet.diversity import hetgppo_action_samples, snd_matrix, system_neural_diversity
from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID

AGENTS = ("agent_0", "agent_1", "agent_2")


def _params(learner, mid: str) -> list[torch.Tensor]:
    return [p.detach().clone() for p in learner.module[mid].parameters()]


def _update(learner, episodes) -> None:
    np.random.seed(123)
    torch.manual_seed(123)
    learner.update(episodes=copy.deepcopy(episodes), num_epochs=SMALL["num_epochs"],
                   minibatch_size=SMALL["minibatch_size"], shuffle_batch_per_epoch=True)


def _obs(learner, episodes) -> torch.Tensor:
    """``[B, n, S]``: the agents' observations of the sampled episodes (rows aligned)."""
    batch = _train_batch(learner, episodes)
    return torch.stack([batch[aid]["obs"] for aid in AGENTS], dim=1)


def _train_batch(learner, episodes) -> dict:
    """The learner connector's train batch of ``episodes`` ({module id: {column: tensor}})."""
    return learner._learner_connector(rl_module=learner.module, batch={},
                                      episodes=copy.deepcopy(episodes), shared_data={},
                                      metrics=learner.metrics)


def test_sharing_all_is_one_network_after_an_update_and_snd_is_zero(ray_session):
    algo, learner, episodes = sampled_learner("hetgppo", sharing="all")
    module = learner.module
    assert module.owners == ["agent_0"] and module.shares_parameters
    before = _params(learner, "agent_0")
    for aid in AGENTS:  # tied at setup
        assert all(torch.equal(a, b) for a, b in zip(_params(learner, aid), before, strict=True))
    _update(learner, episodes)
    after = _params(learner, "agent_0")
    assert all(not torch.equal(a, b) for a, b in zip(after, before, strict=True))  # trained
    for aid in AGENTS[1:]:
        assert all(torch.equal(a, b) for a, b in zip(_params(learner, aid), after, strict=True))
    mean, std = hetgppo_action_samples(module, _obs(learner, episodes))
    assert system_neural_diversity(mean, std).item() == 0.0
    # The EnvRunners get the same weights for every agent.
    algo.env_runner.set_state(learner.get_state(components="rl_module")["rl_module"])
    runner_module = algo.env_runner.module
    for aid in AGENTS[1:]:
        for a, b in zip(runner_module[aid].parameters(), runner_module["agent_0"].parameters(),
                        strict=True):
            assert torch.equal(a, b)
    algo.stop()


def test_groups_with_cohet_share_within_the_group_only(ray_session):
    algo, learner, episodes = sampled_learner(
        "cohet_team", groups={"pair": ["agent_1", "agent_0"]})
    module = learner.module
    assert module.owners == ["agent_0", "agent_2"]
    assert module.loss_weights() == {"agent_0": 0.5, "agent_1": 0.5}
    dynamics_before = _params(learner, DYNAMICS_MODULE_ID)
    _update(learner, episodes)
    p0, p1, p2 = (_params(learner, aid) for aid in AGENTS)
    assert all(torch.equal(a, b) for a, b in zip(p0, p1, strict=True))
    assert not any(torch.equal(a, b) for a, b in zip(p0, p2, strict=True))
    # CoHet's dynamics models stay one per agent and are trained as before.
    assert not any(torch.equal(a, b) for a, b in
                   zip(dynamics_before, _params(learner, DYNAMICS_MODULE_ID), strict=True))
    snd = snd_matrix(*hetgppo_action_samples(module, _obs(learner, episodes)))
    assert snd[0, 1].item() == 0.0 and snd[0, 2].item() > 0 and snd[1, 2].item() > 0
    algo.stop()


def test_shared_update_is_one_module_fed_every_agents_rows(ray_session):
    """Fair IPPO (no messages), sharing all: the owner's gradient from the joint loss equals
    RLlib's PPO loss of the owner's module alone on all agents' rows, concatenated."""
    algo, learner, episodes = sampled_learner("ippo", sharing="all", use_kl_loss=True,
                                              kl_coeff=0.2, entropy_coeff=0.01)
    batch = _train_batch(learner, episodes)
    owner = learner.module["agent_0"]

    def grads() -> list[torch.Tensor]:
        return [p.grad.clone() for p in owner.parameters()]

    fwd = learner.module.forward_train(batch)
    losses = learner.compute_losses(fwd_out=fwd, batch=batch)
    for m in learner.module.values():
        for p in m.parameters():
            p.grad = None
    sum(losses.values()).backward()
    shared = grads()
    for aid in AGENTS[1:]:  # the other agents' parameters are not used
        assert all(p.grad is None for p in learner.module[aid].parameters())

    for m in learner.module.values():
        for p in m.parameters():
            p.grad = None
    rows = {col: torch.cat([batch[aid][col] for aid in AGENTS])
            for col in batch["agent_0"] if isinstance(batch["agent_0"][col], torch.Tensor)}
    config = learner.config.get_config_for_module("agent_0")
    loss = learner.compute_loss_for_module(module_id="agent_0", config=config, batch=rows,
                                           fwd_out=owner.forward_train(rows))
    loss.backward()
    alone = grads()
    algo.stop()
    assert len(shared) == len(alone) > 0
    for a, b in zip(shared, alone, strict=True):
        assert a.abs().max() > 0
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("groups", [[["agent_0", "agent_0"]], [["agent_0"]],
                                    [["agent_0", "agent_1"], ["agent_1", "agent_2"]]])
def test_bad_share_groups_in_the_module_raise(groups):
    from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule

    module = HetGPPOMultiRLModule.__new__(HetGPPOMultiRLModule)
    module.agent_ids = list(AGENTS)
    with pytest.raises(ValueError, match="share_groups must be disjoint groups"):
        module._setup_sharing(groups)


def test_shared_checkpoint_restores_and_exports_one_network_per_group(ray_session, tmp_path):
    from ray.rllib.algorithms.algorithm import Algorithm

    from rllib_cohet.export import export_agent

    algo, learner, episodes = sampled_learner("hetgppo", groups={"g": ["agent_0", "agent_2"]})
    _update(learner, episodes)
    algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group)
    trained = {aid: _params(learner, aid) for aid in AGENTS}
    path = tmp_path / "checkpoint_000000"
    algo.save_to_path(str(path))
    algo.stop()
    restored = Algorithm.from_checkpoint(str(path))
    module = restored.learner_group._learner.module
    assert module.owners == ["agent_0", "agent_1"] and module.loss_weights() == {
        "agent_0": 0.5, "agent_2": 0.5}
    for aid in AGENTS:
        assert all(torch.equal(a, b) for a, b in
                   zip(_params(restored.learner_group._learner, aid), trained[aid], strict=True))
    restored.stop()
    # One exported file per agent; the group's agents' files compute the same.
    files = {aid: export_agent(path, aid, tmp_path / f"{aid}.pt").path for aid in AGENTS}
    agents = {aid: torch.jit.load(str(f)) for aid, f in files.items()}
    obs = torch.randn(5, learner.module.layout.size)
    z = {aid: a.message(obs) for aid, a in agents.items()}
    assert torch.equal(z["agent_0"], z["agent_2"]) and not torch.equal(z["agent_0"], z["agent_1"])
