"""No tensor factory without ``device=``: the hot paths run with ``meta`` as torch's default
device on CPU inputs, so any ``torch.zeros(...)`` / ``torch.arange(...)`` that forgets the
inputs' device makes a meta tensor and the first op mixing it with the CPU data raises (on
CUDA the same call would put a CPU tensor beside CUDA data)."""

from __future__ import annotations

import copy

import pytest
import torch
from ray.rllib.core.columns import Columns
from small_learner import SMALL, sampled_learner


def _no_meta(tree) -> None:
    for x in (tree.values() if isinstance(tree, dict) else tree):
        if isinstance(x, dict):
            _no_meta(x)
        elif isinstance(x, torch.Tensor):
            assert x.device.type == "cpu", x.device


@pytest.mark.parametrize("settings", [{}, {"beta_mode": "percent"}])
def test_forward_loss_backward_and_connectors_under_a_meta_default_device(ray_session,
                                                                           settings):
    algo, learner, episodes = sampled_learner("cohet_team", **settings)
    try:
        runner = algo.env_runner
        obs = runner.env.batch.reset(seed=0)
        with torch.device("meta"):
            # the EnvRunner's joint forward (the module's acting step) ...
            a, a_env, extra = runner.act(obs, explore=True, random_actions=False, t=0)
            # ... the learner connector pipeline (AddJointEmbeddings, CoHetIntrinsicReward,
            # GAE) ...
            batch = learner._learner_connector(
                rl_module=learner.module, batch={}, episodes=copy.deepcopy(episodes),
                shared_data={}, metrics=None)
            # ... and one joint PPO loss + backward on a minibatch.
            mb = {mid: {k: v[: SMALL["minibatch_size"]] for k, v in b.items()
                        if isinstance(v, torch.Tensor)}
                  for mid, b in batch.items() if mid.startswith("agent_")}
            fwd = learner.module.forward_train(mb)
            learner._joint_loss = True
            losses = learner.compute_losses(fwd_out=fwd, batch=mb)
            total = sum(loss for loss in losses.values())
            total.backward()
        _no_meta([a, a_env, *extra.values(), total])
        _no_meta({mid: dict(b) for mid, b in batch.items()})
        assert torch.isfinite(total)
        grads = [p.grad for p in learner.module["agent_0"].parameters() if p.grad is not None]
        assert grads and all(g.device.type == "cpu" and torch.isfinite(g).all() for g in grads)
        assert Columns.ADVANTAGES in batch["agent_0"]
    finally:
        algo.stop()
