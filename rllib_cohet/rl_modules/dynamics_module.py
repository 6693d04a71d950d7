"""CoHet's per-agent dynamics models f_i, as one learner-only RLModule.

Agent i's dynamics model predicts its next observation from its observation and action
(Eq. 5 applies it to other agents' inputs): ``ô^t = f_i(o^t, a^t)``. Each f_i is a three-layer
MLP with ReLU (paper Sec. 4.1; hidden size 128 as in the reference code) with its own
parameters, trained on agent i's own transitions only with the mean squared error, its own
optimizer and learning rate (``dynamics_lr``, default 1e-3). The loss may be restricted to
a slice ``[start, stop)`` of the observation dims (``loss_dims``; the authors' navigation and
reverse transport scripts train on dims 0:6); the model still predicts every dim, and the
intrinsic reward compares all of them.

The module is ``learner_only``: EnvRunners never build it (agents act without it), but it is
part of the Learner's MultiRLModule and so of every checkpoint. Its train batch is written by
:class:`~rllib_cohet.connectors.CoHetIntrinsicReward` under :data:`DYNAMICS_MODULE_ID`.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis import SelfSupervisedLossAPI
from ray.rllib.core.rl_module.torch import TorchRLModule
from ray.rllib.utils.annotations import override

from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.nn import StackedMLP, make_mlp

DYNAMICS_MODULE_ID = "cohet_dynamics"
DYN_INPUT = "dynamics_input"  # [B, n, D + A]: o_i^t || a_i^t for every agent i
DYN_TARGET = "dynamics_target"  # [B, n, D]: o_i^{t+1}
DYN_PRED = "dynamics_prediction"  # [B, n, D]: f_i(o_i^t, a_i^t)


class CoHetDynamicsModule(TorchRLModule, SelfSupervisedLossAPI):
    """``f_i`` for every agent i: ``[B, n, D + A] -> [B, n, D]`` (each agent on its own input).

    ``model_config`` (all set by the builder): ``agent_ids`` (agent-axis order), ``hidden``
    (:attr:`~rllib_cohet.settings.IntrinsicSettings.dynamics_hidden`), ``obs_layout``
    (the env's :class:`~rllib_cohet.envs.ObsLayout`; D is its scenario observation's size)
    and ``loss_dims`` (``None``: the loss over all D dims; ``[start, stop)``: over those).
    Its observation and action spaces are one agent's (set by the CoHet learner from the
    agents' specs).
    """

    @override(TorchRLModule)
    def setup(self) -> None:
        self.agent_ids = list(self.model_config["agent_ids"])
        self.layout = ObsLayout.for_space(self.model_config["obs_layout"],
                                          self.observation_space)
        self.obs_dim = self.layout.obs_dim
        self.act_dim = self.action_space.shape[0]
        hidden = int(self.model_config["hidden"])
        dims = self.model_config["loss_dims"]
        self.loss_dims = slice(None) if dims is None else slice(int(dims[0]), int(dims[1]))
        # Linear(D+A, h) - ReLU - Linear(h, h) - ReLU - Linear(h, D), one per agent
        self.f = torch.nn.ModuleList(
            make_mlp(self.obs_dim + self.act_dim, (hidden, hidden), self.obs_dim, "relu")
            for _ in self.agent_ids
        )

    def stacked(self) -> StackedMLP:
        """All agents' f_i, stacked for one batched call (differentiable)."""
        return StackedMLP.from_mlps(list(self.f))

    def predict_own(self, x: torch.Tensor) -> torch.Tensor:
        """``f_i(o_i, a_i)``: ``[B, n, D + A] -> [B, n, D]``."""
        return self.stacked()(x)

    def predict_all(self, x: torch.Tensor) -> torch.Tensor:
        """Every model on every agent's input (Eq. 5): ``[B, n, D + A] -> [B, n, n, D]``.

        Returns ``predictions[b, j, i] = f_j(o_i^t, a_i^t)`` (predictor j, target i), the
        layout :func:`rllib_cohet.intrinsic.intrinsic_reward` takes.
        """
        b, n, d = x.shape
        # out[b, i, j] = f_j(x[b, i]): agent axis j, batch axes (b, i)
        out = self.stacked()(x.unsqueeze(2).expand(b, n, n, d))
        return out.transpose(1, 2)

    def predict_pairs(self, x: torch.Tensor, pairs: torch.Tensor) -> torch.Tensor:
        """Eq. 5 for the selected (predictor j, target i) pairs only: ``[B, n, n, D]``.

        Args:
            x: ``[B, n, D + A]`` every agent's o_i^t || a_i^t.
            pairs: ``[B, n, n]`` bool, ``pairs[b, j, i]``: compute f_j(o_i^t, a_i^t).

        Returns:
            ``predictions[b, j, i] = f_j(o_i^t, a_i^t)`` where ``pairs`` holds, 0 elsewhere.
            The cost is one MLP row per selected pair (CoHet_team needs only neighbours).
        """
        b, j, i = pairs.nonzero(as_tuple=True)
        out = x.new_zeros(*pairs.shape, self.obs_dim)
        out[b, j, i] = self.stacked().forward_indexed(x[b, i], j)
        return out

    @override(TorchRLModule)
    def _forward(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        return {DYN_PRED: self.predict_own(batch[DYN_INPUT])}

    @override(SelfSupervisedLossAPI)
    def compute_self_supervised_loss(
        self, *, learner, module_id: str, config, batch: dict[str, Any], fwd_out: dict[str, Any]
    ) -> torch.Tensor:
        """Sum over agents of agent i's MSE on its own transitions (bootstrap rows masked).

        The mean squared error runs over the ``loss_dims`` slice of the observation dims.
        Logs ``(agent_id, "dynamics_loss")`` per agent.
        """
        diff = fwd_out[DYN_PRED] - batch[DYN_TARGET]  # [B, n, D]
        err = diff[..., self.loss_dims].square().mean(dim=-1)  # [B, n]
        mask = batch[Columns.LOSS_MASK].float().unsqueeze(-1)  # [B, 1]
        per_agent = (err * mask).sum(dim=0) / mask.sum().clamp_min(1.0)  # [n]
        for k, aid in enumerate(self.agent_ids):
            learner.metrics.log_value((aid, "dynamics_loss"), per_agent[k].detach(), window=1)
        return per_agent.sum()
