"""Metrics logged once per update reduce to RLlib's per-minibatch ones: every leaf, every kind."""

import copy

import numpy as np
import pytest
import torch
import tree
from ray.rllib.utils.metrics.metrics_logger import MetricsLogger
from small_learner import SMALL, sampled_learner

KL_COEFF = 0.2


def _update(learner, episodes, state, seq_no, per_update: bool, alternate: bool = False):
    learner.set_state(state)
    if alternate:  # every other minibatch (the last one too) takes RLlib's per-module loss
        group, count = type(learner)._joint_group, [0]

        def alternating(fwd_out, batch):
            count[0] += 1
            return group(learner, fwd_out, batch) if count[0] % 2 else []

        learner._joint_group = alternating
    for coeff in learner.curr_kl_coeffs_per_module.values():  # made on first use, after the
        coeff.data.fill_(KL_COEFF)  # state was taken: set_state does not reset them
    learner._weights_seq_no = seq_no  # the off-policyness and the logged sequence number
    learner.metrics = MetricsLogger(stats_cls_lookup=learner.config.stats_cls_lookup)
    learner._per_update_metrics = per_update
    calls, log_value = [], learner.metrics.log_value

    def counted(key, *args, **kwargs):
        calls.append(key)
        return log_value(key, *args, **kwargs)

    learner.metrics.log_value = counted
    np.random.seed(123)  # the aligned iterator's permutations
    torch.manual_seed(123)
    results = learner.update(episodes=copy.deepcopy(episodes), num_epochs=SMALL["num_epochs"],
                             minibatch_size=SMALL["minibatch_size"],
                             shuffle_batch_per_epoch=True)
    if alternate:
        del learner._joint_group
        assert count[0] % 2 == 0, count  # an even number of minibatches: the last one fell back
    params = {f"{mid}/{k}": v.detach().clone() for mid, m in learner.module.items()
              for k, v in m.named_parameters()}
    return params, results, len(calls)


def _leaves(results) -> dict:
    """Flat ``{path: reduced value}``; throughputs (timing) and timers are left out."""
    return {"/".join(map(str, path)): value.peek() if hasattr(value, "peek") else value
            for path, value in tree.flatten_with_path(results)
            if not any("throughput" in str(p) or "timer" in str(p) for p in path)}


@pytest.mark.parametrize("variant, settings, alternate", [
    ("cohet_team", {}, False),  # the joint loss, the dynamics models' own per-module loss
    ("hetgppo", {"use_kl_loss": True, "kl_coeff": KL_COEFF}, False),  # the KL is read back
    ("hetgppo", {}, True),  # joint and RLlib's per-module loss in turns: the last one wins
])
def test_per_update_metrics_reduce_to_rllibs(ray_session, variant, settings, alternate):
    algo, learner, episodes = sampled_learner(variant, **settings)
    state, seq_no = copy.deepcopy(learner.get_state()), learner._weights_seq_no
    reference_params, reference, reference_calls = _update(
        learner, episodes, state, seq_no, per_update=False, alternate=alternate)
    params, ours, calls = _update(learner, episodes, state, seq_no, per_update=True,
                                  alternate=alternate)
    assert calls < reference_calls / (2 if alternate else 3), (calls, reference_calls)
    algo.stop()
    reference, ours = _leaves(reference), _leaves(ours)
    assert reference_params.keys() == params.keys()
    for k in params:
        assert torch.equal(params[k], reference_params[k]), k
    assert reference.keys() == ours.keys(), sorted(set(reference) ^ set(ours))
    for key in reference:
        assert np.array_equal(np.asarray(ours[key]), np.asarray(reference[key])), (
            key, ours[key], reference[key])
    # the kinds this checks: steps as sums, a lifetime sum, means, window-1 values, the KL
    steps = reference["agent_0/num_module_steps_trained"]
    assert steps >= SMALL["num_epochs"] * 600 and steps % SMALL["minibatch_size"] == 0
    assert reference["__all_modules__/num_module_steps_trained"] >= 3 * steps  # + dynamics
    assert reference["__all_modules__/num_env_steps_trained"] >= steps
    assert reference["agent_0/weights_seq_no"] == seq_no + 1
    assert "agent_0/diff_num_grad_updates_vs_sampler_policy" in reference
    assert reference["agent_0/module_train_batch_size_mean"] == SMALL["minibatch_size"]
    assert "agent_0/policy_loss" in reference and "agent_0/vf_loss" in reference
    if settings.get("use_kl_loss"):
        assert "agent_0/curr_kl_coeff" in reference
