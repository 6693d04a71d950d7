"""The joint PPO loss is RLlib's per-module PPO loss bit for bit: losses, metrics, update."""

import copy

import numpy as np
import pytest
import torch
from small_learner import SMALL, sampled_learner

from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID

KL_COEFF = 0.2


def _update(learner, episodes, state, joint: bool):
    learner.set_state(state)
    # The state was taken before the first update made the KL coefficients (they are made on
    # first use), so it does not reset the ones the reference update adapted.
    for coeff in learner.curr_kl_coeffs_per_module.values():
        coeff.data.fill_(KL_COEFF)
    learner._joint_loss = joint
    calls = []
    group = learner._joint_group

    def counted(*args):
        calls.append(group(*args))
        return calls[-1]

    learner._joint_group = counted
    np.random.seed(123)  # the aligned iterator's permutations
    torch.manual_seed(123)
    results = learner.update(episodes=copy.deepcopy(episodes), num_epochs=SMALL["num_epochs"],
                             minibatch_size=SMALL["minibatch_size"],
                             shuffle_batch_per_epoch=True)
    del learner._joint_group
    params = {f"{mid}/{k}": v.detach().clone() for mid, m in learner.module.items()
              for k, v in m.named_parameters()}
    return params, results, calls


@pytest.mark.parametrize("variant, settings", [
    ("cohet_team", {}),  # KL term off (the project profile), dynamics models on the side
    ("hetgppo", {"use_kl_loss": True, "kl_coeff": KL_COEFF, "entropy_coeff": 0.01,
                 "vf_clip_param": 0.5}),  # the reference profile's KL term, clipped values
    ("ippo", {"use_kl_loss": True, "kl_coeff": KL_COEFF}),  # the fair IPPO: no messages
])
def test_joint_loss_update_is_rllibs_bit_for_bit(ray_session, variant, settings):
    algo, learner, episodes = sampled_learner(variant, **settings)
    state = copy.deepcopy(learner.get_state())
    before = {f"{mid}/{k}": v.detach().clone() for mid, m in learner.module.items()
              for k, v in m.named_parameters()}
    reference, ref_results, ref_calls = _update(learner, episodes, state, joint=False)
    joint, results, calls = _update(learner, episodes, state, joint=True)
    algo.stop()
    assert ref_calls == [] and len(calls) >= 9  # >= 3 epochs x 3 minibatches, all joint
    assert all(g == ["agent_0", "agent_1", "agent_2"] for g in calls)
    assert reference.keys() == joint.keys()
    moved = [k for k in before if not torch.equal(before[k], reference[k])]
    assert len(moved) == len(before), sorted(set(before) - set(moved))  # all were trained
    if variant == "cohet_team":
        assert any(k.startswith(DYNAMICS_MODULE_ID) for k in moved)
    for k in reference:
        assert torch.equal(joint[k], reference[k]), k
    for mid in ("agent_0", "agent_1", "agent_2"):  # the loss metrics RLlib logs per module
        for key in ("policy_loss", "vf_loss", "vf_loss_unclipped", "vf_explained_var",
                    "entropy", "mean_kl_loss", "curr_kl_coeff"):
            if key == "curr_kl_coeff" and not settings.get("use_kl_loss"):
                continue  # logged only with the KL term
            theirs, ours = ref_results[mid][key], results[mid][key]
            assert float(ours) == float(theirs), (mid, key, ours, theirs)
