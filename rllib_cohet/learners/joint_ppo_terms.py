"""The joint PPO loss terms as one pure torch function on ``[n, B]`` tensors (no Ray).

:class:`~rllib_cohet.learners.joint_ppo_loss.JointPPOLossMixin` gathers every agent's
columns from RLlib's batch and forward output, stacks them by agent and calls
:func:`joint_ppo_terms`; the GPU check (``benchmarks/gpu_check.py``) calls it on machines
without Ray. For agent ``i`` (the bar: a mean over the agent's rows where
``Columns.LOSS_MASK`` holds):

.. math::
    L_i = \\overline{-\\min(A_i r_i, A_i\\,\\mathrm{clip}(r_i, 1 - \\epsilon, 1 + \\epsilon))
          + c_{vf}\\,\\mathrm{clip}((V_i - \\hat V_i)^2, 0, c_{clip})
          - c_{ent,i}\\,H_i} + \\beta_{KL,i}\\,\\overline{KL_i},
    \\qquad r_i = \\exp(\\log\\pi_i(a_i) - \\log\\pi_{i,old}(a_i))

term for term as RLlib 2.61's ``PPOTorchLearner.compute_loss_for_module`` writes it, with
the diagonal Gaussian of RLlib's ``TorchDiagGaussian`` (the same torch ops, so the same bits).
"""

from __future__ import annotations

from typing import NamedTuple

import torch

#: RLlib's ``ray.rllib.utils.numpy.SMALL_NUMBER`` (the explained variance's guard).
SMALL_NUMBER = 1e-6


class JointPPOTerms(NamedTuple):
    """Per agent ``[n]``: the loss ``L_i`` and the metrics RLlib logs for it."""

    total: torch.Tensor
    policy_loss: torch.Tensor
    vf_loss: torch.Tensor
    vf_loss_unclipped: torch.Tensor
    vf_explained_var: torch.Tensor
    entropy: torch.Tensor
    mean_kl: torch.Tensor | None  # None without the KL term


def diag_gaussian(logits: torch.Tensor) -> torch.distributions.Normal:
    """RLlib's ``TorchDiagGaussian.from_logits``: ``logits = [mean || log_std]``."""
    loc, log_std = logits.chunk(2, dim=-1)
    return torch.distributions.Normal(loc, log_std.exp(), validate_args=False)


def masked_mean(loss_mask: torch.Tensor | None):
    """``[n, B] -> [n]``: the mean over each agent's valid rows (all rows without a mask).

    The valid rows are found once (one ``nonzero``, a host sync): each boolean index
    ``x[:, mask]`` would find them again; ``index_select`` takes the same entries in the
    same order, so each mean is the same number.
    """
    if loss_mask is None:
        return lambda x: torch.mean(x, dim=1)
    num_valid = torch.sum(loss_mask)
    valid = loss_mask.nonzero().squeeze(1)
    return lambda x: torch.sum(x.index_select(1, valid), dim=1) / num_valid


def joint_ppo_terms(
    *,
    curr_logits: torch.Tensor,
    prev_logits: torch.Tensor,
    actions: torch.Tensor,
    action_logp: torch.Tensor,
    advantages: torch.Tensor,
    values: torch.Tensor,
    value_targets: torch.Tensor,
    loss_mask: torch.Tensor | None,
    clip_param: float,
    vf_clip_param: float,
    vf_loss_coeff: float,
    entropy_coeff: torch.Tensor,
    kl_coeff: torch.Tensor | None,
) -> JointPPOTerms:
    """Every agent's PPO loss and metrics at once (module docstring).

    Args:
        curr_logits, prev_logits: ``[n, B, 2A]`` the action distribution inputs of the
            train forward and of sampling (``Columns.ACTION_DIST_INPUTS``).
        actions: ``[n, B, A]``; action_logp: ``[n, B]`` (sampling's log-probabilities).
        advantages, value_targets: ``[n, B]`` (GAE's).
        values: ``[n, B]``, each agent's ``V_i`` from its own value head.
        loss_mask: ``[B]`` bool, the rows that count (the same for every agent), or None.
        clip_param, vf_clip_param, vf_loss_coeff: PPO's epsilon, c_clip and c_vf.
        entropy_coeff: ``[n, 1]`` each agent's c_ent (on the batch's device).
        kl_coeff: ``[n]`` each agent's beta_KL, or None without the KL term.
    """
    mean = masked_mean(loss_mask)
    curr, prev = diag_gaussian(curr_logits), diag_gaussian(prev_logits)
    ratio = torch.exp(curr.log_prob(actions).sum(-1) - action_logp)
    mean_kl = (mean(torch.distributions.kl.kl_divergence(prev, curr).sum(-1))
               if kl_coeff is not None else None)
    entropy = curr.entropy().sum(-1)
    surrogate = torch.min(
        advantages * ratio,
        advantages * torch.clamp(ratio, 1 - clip_param, 1 + clip_param),
    )
    vf_loss = torch.pow(values - value_targets, 2.0)
    vf_clipped = torch.clamp(vf_loss, 0, vf_clip_param)
    # RLlib's explained_variance(targets_i, V_i) for every agent (row-wise variances)
    explained = torch.maximum(
        1 - torch.var(value_targets - values, dim=1)
        / (torch.var(value_targets, dim=1) + SMALL_NUMBER),
        torch.tensor(-1.0, device=values.device))
    total = mean(-surrogate + vf_loss_coeff * vf_clipped - entropy_coeff * entropy)
    if kl_coeff is not None:
        total = total + kl_coeff * mean_kl
    return JointPPOTerms(
        total=total, policy_loss=-mean(surrogate), vf_loss=mean(vf_clipped),
        vf_loss_unclipped=mean(vf_loss), vf_explained_var=explained,
        entropy=mean(entropy), mean_kl=mean_kl,
    )
