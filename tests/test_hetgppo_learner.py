"""The HetGPPO learner: rows aligned in every minibatch; HetGPPO and IPPO train; checkpoints."""

import numpy as np
import pytest
import torch
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.core.columns import Columns

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasBatch, VmasConfig
from rllib_cohet.learners import HetGPPOLearner

SMALL = {"train_batch_size_per_learner": 600, "minibatch_size": 200, "num_epochs": 3}


class StockIteratorHetGPPOLearner(HetGPPOLearner):
    """HetGPPO's learner, but with RLlib's stock (per-module shuffling) minibatch iterator."""

    def _create_iterator_if_necessary(self, **kwargs):
        return PPOTorchLearner._create_iterator_if_necessary(self, **kwargs)


def _aligned_fraction(batch) -> float:
    """Share of minibatch rows whose agents are the same sub-env at the same timestep.

    In simple_spread, agent 0 observes agent 1's position relative to its own (scenario obs
    10:12); on an aligned row this equals the difference of their own positions.
    """
    obs0, obs1 = batch["agent_0"][Columns.OBS], batch["agent_1"][Columns.OBS]
    observed = obs0[:, 10:12]
    actual = obs1[:, 14:16] - obs0[:, 14:16]  # noise-free positions (after the 14 obs values)
    return float(torch.isclose(observed, actual, atol=1e-4).all(dim=-1).float().mean())


def _minibatch_alignment(learner_class) -> list[float]:
    config = build_ppo_config(
        "mpe/simple_spread", "hetgppo", **{"max_steps": 25},
        num_envs_per_env_runner=30, **SMALL, seed=0,
    ).training(learner_class=learner_class, shuffle_batch_per_epoch=True)
    algo = config.build_algo()
    learner = algo.learner_group._learner
    seen, compute_losses = [], learner.compute_losses

    def recording(*, fwd_out, batch):
        seen.append(_aligned_fraction(batch))
        return compute_losses(fwd_out=fwd_out, batch=batch)

    learner.compute_losses = recording
    algo.train()
    algo.stop()
    return seen


def test_rows_are_aligned_in_every_minibatch_the_loss_sees(ray_session):
    fractions = _minibatch_alignment(HetGPPOLearner)
    assert len(fractions) >= 9  # 3 epochs x 600 rows / 200, plus bootstrap rows
    assert all(f == 1.0 for f in fractions)


def test_the_same_check_fails_with_rllibs_stock_iterator(ray_session):
    fractions = _minibatch_alignment(StockIteratorHetGPPOLearner)
    assert min(fractions) < 0.5  # shuffled per agent: most rows misaligned


def _weights(algo):
    module = algo.learner_group._learner.module["agent_0"]
    return torch.cat([p.detach().flatten().clone() for p in module.parameters()])


@pytest.mark.parametrize("variant", ["hetgppo", "ippo"])
@pytest.mark.parametrize("scenario", ["navigation", "sampling"])
def test_trains_two_iterations(ray_session, scenario, variant):
    # 60 sub-envs: one 10-step episode each per iteration (on sampling, one of VMAS's
    # batched resets, seconds each, instead of two)
    config = build_ppo_config(
        scenario, variant, **{"max_steps": 10}, num_envs_per_env_runner=60,
        **{**SMALL, "lr": 1e-3}, seed=0,
    )
    algo = config.build_algo()
    before = _weights(algo)
    results = [algo.train() for _ in range(2)]
    after = _weights(algo)
    algo.stop()
    runners = results[-1]["env_runners"]
    assert runners["num_env_steps_sampled_lifetime"] == 1200
    assert runners["episode_len_mean"] == 10
    assert np.isfinite(runners["team_episode_return_mean"])
    for aid, learner in results[-1]["learners"].items():
        if aid.startswith("agent_"):
            assert np.isfinite(learner["policy_loss"]) and np.isfinite(learner["vf_loss"])
    assert not torch.allclose(before, after)


def test_checkpoint_round_trip_gives_identical_deterministic_actions(ray_session, tmp_path):
    config = build_ppo_config(
        "navigation", "hetgppo", **{"max_steps": 10}, num_envs_per_env_runner=30,
        **{**SMALL, "lr": 1e-3}, seed=0,
    )
    algo = config.build_algo()
    algo.train()
    algo.save_to_path(str(tmp_path))
    restored = Algorithm.from_checkpoint(str(tmp_path))
    obs = VmasBatch(VmasConfig(), num_envs=8).reset(seed=3)
    batch = {f"agent_{k}": {Columns.OBS: obs[:, k]} for k in range(4)}

    def actions(a):
        out = a.learner_group._learner.module.forward_inference(batch)
        runner_out = a.env_runner.module.forward_inference(batch)
        return [out[f"agent_{k}"][Columns.ACTION_DIST_INPUTS] for k in range(4)], [
            runner_out[f"agent_{k}"][Columns.ACTION_DIST_INPUTS] for k in range(4)]

    (learner_a, runner_a), (learner_b, runner_b) = actions(algo), actions(restored)
    for x, y, r, s in zip(learner_a, learner_b, runner_a, runner_b, strict=True):
        assert torch.equal(x, y) and torch.equal(r, s) and torch.equal(x, r)
    algo.stop()
    restored.stop()
