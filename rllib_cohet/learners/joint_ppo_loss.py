"""RLlib's PPO loss for all agents of a joint module at once, on tensors stacked by agent.

RLlib's ``Learner.compute_losses`` calls ``PPOTorchLearner.compute_loss_for_module`` once per
module: per agent and minibatch about fifty small tensor ops (the Gaussian's log-probability,
entropy and KL, the clipped surrogate, the value loss, five masked means, each a boolean
index and a host sync) and a ``MetricsLogger.log_dict``. With HetGPPO's agents in one
:class:`~rllib_cohet.rl_modules.HetGPPOMultiRLModule` and rows aligned across agents, the same
terms can be computed once on ``[n, B]`` tensors (agent axis first). :class:`JointPPOLossMixin`
does that, term for term as RLlib 2.61 writes them:

.. math::
    L_i = \\overline{-\\min(A_i r_i, A_i\\,\\mathrm{clip}(r_i, 1 - \\epsilon, 1 + \\epsilon))
          + c_{vf}\\,\\mathrm{clip}((V_i - \\hat V_i)^2, 0, c_{clip})
          - c_{ent,i}\\,H_i} + \\beta_{KL,i}\\,\\overline{KL_i},
    \\qquad r_i = \\exp(\\log\\pi_i(a_i) - \\log\\pi_{i,old}(a_i))

where the bar is a mean over agent ``i``'s rows (masked by ``Columns.LOSS_MASK``). Each
per-agent reduction is a reduction along one row of a contiguous ``[n, B]`` tensor, which
torch computes exactly as the reduction of that agent's own ``[B]`` tensor, and every other op
is elementwise, so each agent's loss, metrics and gradients are bitwise RLlib's
(``tests/test_joint_ppo_loss.py``). Each agent's value ``V_i`` is still its own module's
``compute_values``; each agent's metrics are logged under its module id as RLlib does (the
adaptive KL coefficient reads them). Modules outside the joint module (CoHet's dynamics
models) and any case the joint path does not cover (other distributions, unequal loss masks,
per-module configs that differ, no critic) take RLlib's per-module path.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.algorithms.ppo.ppo import (
    LEARNER_RESULTS_KL_KEY,
    LEARNER_RESULTS_VF_EXPLAINED_VAR_KEY,
    LEARNER_RESULTS_VF_LOSS_UNCLIPPED_KEY,
)
from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import TorchDiagGaussian
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY, Learner
from ray.rllib.core.rl_module.apis import SelfSupervisedLossAPI
from ray.rllib.evaluation.postprocessing import Postprocessing
from ray.rllib.utils.annotations import override

from rllib_cohet.learners.joint_ppo_terms import joint_ppo_terms
from rllib_cohet.learners.per_update_metrics import PerUpdateMetricsMixin
from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule

#: The PPO config fields the loss reads; the agents of one joint loss must agree on them.
_LOSS_FIELDS = ("clip_param", "vf_clip_param", "vf_loss_coeff", "use_kl_loss", "use_critic")


class JointPPOLossMixin(PerUpdateMetricsMixin):
    """Mixed in before a ``PPOTorchLearner`` subclass: one PPO loss call for all agents.

    ``_joint_loss = False`` (a class or instance attribute; tests only) gives RLlib's own
    per-module loss, the reference the joint loss is tested against.
    """

    _joint_loss: bool = True

    @override(Learner)
    def compute_losses(self, *, fwd_out: dict[str, Any], batch: dict[str, Any]) -> dict[str, Any]:
        group = self._joint_group(fwd_out, batch) if self._joint_loss else []
        module = self.module.unwrapped() if hasattr(self.module, "unwrapped") else self.module
        if getattr(module, "shares_parameters", False) and group != module.agent_ids:
            raise ValueError(
                "parameter sharing (policy.sharing/groups) needs the joint PPO loss of every "
                f"agent (each shared value head is its owner's); it covers {group} of "
                f"{module.agent_ids}")
        losses = self._joint_ppo_losses(group, fwd_out, batch) if group else {}
        rest = {mid: out for mid, out in fwd_out.items() if mid not in losses}
        if rest:
            self.forget_last_values(rest)  # RLlib's loss logs these modules' metrics itself
            losses.update(super().compute_losses(fwd_out=rest, batch=batch))
        return losses

    def _joint_group(self, fwd_out: dict[str, Any], batch: dict[str, Any]) -> list[str]:
        """The agent ids whose loss :meth:`_joint_ppo_losses` computes ([]: none)."""
        module = self.module.unwrapped() if hasattr(self.module, "unwrapped") else self.module
        if not isinstance(module, HetGPPOMultiRLModule):
            return []
        group = list(module.agent_ids)
        if len(group) < 2 or any(mid not in fwd_out or mid not in batch for mid in group):
            return []
        configs = [self.config.get_config_for_module(mid) for mid in group]
        if any(getattr(c, f) != getattr(configs[0], f) for c in configs for f in _LOSS_FIELDS):
            return []
        if not configs[0].use_critic:
            return []
        for mid in group:
            agent = self.module[mid].unwrapped()
            if isinstance(agent, SelfSupervisedLossAPI) or not (
                agent.get_train_action_dist_cls() is TorchDiagGaussian
                and agent.get_exploration_action_dist_cls() is TorchDiagGaussian
            ):
                return []
        masks = [batch[mid].get(Columns.LOSS_MASK) for mid in group]
        if any(m is None for m in masks) and any(m is not None for m in masks):
            return []
        if masks[0] is not None and not all(torch.equal(m, masks[0]) for m in masks[1:]):
            return []
        return group

    def _joint_ppo_losses(
        self, group: list[str], fwd_out: dict[str, Any], batch: dict[str, Any]
    ) -> dict[str, torch.Tensor]:
        """``{agent id: L_i}`` for every agent of ``group`` (module docstring), and their
        metrics logged per agent."""
        config = self.config.get_config_for_module(group[0])

        def stacked(column: str, source: dict[str, Any] = batch) -> torch.Tensor:
            return torch.stack([source[mid][column] for mid in group])  # [n, B, ...]

        owner = getattr(self.module.unwrapped() if hasattr(self.module, "unwrapped")
                        else self.module, "owner", {})
        values = torch.stack([  # V_i: each agent's own value head (shared: its owner's) on h_i
            self.module[owner.get(mid, mid)].unwrapped().compute_values(
                batch[mid], embeddings=fwd_out[mid].get(Columns.EMBEDDINGS))
            for mid in group
        ])
        entropy_coeff = torch.tensor(
            [float(self.entropy_coeff_schedulers_per_module[mid].get_current_value())
             for mid in group], device=values.device,
        )[:, None]
        terms = joint_ppo_terms(
            curr_logits=stacked(Columns.ACTION_DIST_INPUTS, fwd_out),
            prev_logits=stacked(Columns.ACTION_DIST_INPUTS),
            actions=stacked(Columns.ACTIONS),
            action_logp=stacked(Columns.ACTION_LOGP),
            advantages=stacked(Postprocessing.ADVANTAGES),
            values=values,
            value_targets=stacked(Postprocessing.VALUE_TARGETS),
            loss_mask=batch[group[0]].get(Columns.LOSS_MASK),
            clip_param=config.clip_param,
            vf_clip_param=config.vf_clip_param,
            vf_loss_coeff=config.vf_loss_coeff,
            entropy_coeff=entropy_coeff,
            kl_coeff=(torch.stack([self.curr_kl_coeffs_per_module[mid] for mid in group])
                      if config.use_kl_loss else None),
        )
        zero = torch.tensor(0.0, device=values.device)
        # Per agent, by one unbind per metric (views, as indexing each agent would give)
        per_agent = {
            POLICY_LOSS_KEY: terms.policy_loss.unbind(0),
            VF_LOSS_KEY: terms.vf_loss.unbind(0),
            LEARNER_RESULTS_VF_LOSS_UNCLIPPED_KEY: terms.vf_loss_unclipped.unbind(0),
            LEARNER_RESULTS_VF_EXPLAINED_VAR_KEY: terms.vf_explained_var.unbind(0),
            ENTROPY_KEY: terms.entropy.unbind(0),
            LEARNER_RESULTS_KL_KEY: (terms.mean_kl.unbind(0) if config.use_kl_loss
                                     else (zero,) * len(group)),
        }
        for k, mid in enumerate(group):
            # RLlib's log_dict(stats, key=mid, window=1), logged once per update
            for name, values in per_agent.items():
                self.log_last_value((mid, name), values[k])
        return dict(zip(group, terms.total.unbind(0), strict=True))

