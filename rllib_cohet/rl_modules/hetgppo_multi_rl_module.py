"""The joint HetGPPO forward over all agents: encoders, message passing, decoders.

One call runs every agent's networks for every sub-env, batched across agents: each agent's
parameters are stacked at call time (:class:`~rllib_cohet.nn.StackedMLP`, differentiable,
so gradients reach each agent's own RLModule) and the graph of all sub-envs is one PyG
message-passing call (:class:`~rllib_cohet.nn.HetGPPOConv`). No agent runs its network over
the whole graph to keep one node. Gradients of agent i's loss reach agent j's encoder
through z_j (differentiable communication).

RLlib's base MultiRLModule calls each sub-module on its own; this class overrides
``_forward_inference``, ``_forward_exploration`` and ``_forward_train`` with the joint
forward. Every agent's batch must be present and row-aligned (row r of every agent: the same
sub-env at the same timestep), which the batched EnvRunner and
:class:`~rllib_cohet.learners.AlignedPPOTorchLearner` guarantee.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModule
from ray.rllib.utils.annotations import override

from rllib_cohet.envs.vmas_batch import agent_index
from rllib_cohet.nn import HetGPPOConv, StackedMLP
from rllib_cohet.rl_modules.hetgppo_agent_module import HetGPPOAgentModule


class HetGPPOMultiRLModule(MultiRLModule):
    """All agents' :class:`HetGPPOAgentModule` s, run jointly."""

    @override(MultiRLModule)
    def setup(self) -> None:
        super().setup()
        # The agents; other modules (e.g. CoHet's learner-only dynamics models) run alone.
        self.agent_ids = sorted(
            (mid for mid, m in self._rl_modules.items() if isinstance(m, HetGPPOAgentModule)),
            key=agent_index,
        )
        if not self.agent_ids:
            raise ValueError("HetGPPOMultiRLModule needs a HetGPPOAgentModule per agent.")
        modules = [self._rl_modules[aid] for aid in self.agent_ids]
        layouts = {m.layout for m in modules}
        radii = {m.comm_radius for m in modules}
        if len(layouts) != 1 or len(radii) != 1:
            raise ValueError(
                f"All agents must share one observation layout and comm_radius; got "
                f"{layouts} and {radii}."
            )
        (self.layout,) = layouts
        (self.comm_radius,) = radii
        self.conv = HetGPPOConv()

    def joint_embeddings(self, batch: dict[str, dict[str, Any]]) -> torch.Tensor:
        """``h``, ``[B, n, H]``: Eq. 1 for every agent of every row.

        Args:
            batch: ``{agent_id: {Columns.OBS: [B, S]}}`` for every agent, rows aligned.
        """
        missing = [aid for aid in self.agent_ids if aid not in batch]
        if missing:
            raise ValueError(f"The joint forward needs every agent's batch; missing {missing}.")
        obs = torch.stack([batch[aid][Columns.OBS] for aid in self.agent_ids], dim=1)
        modules = [self._rl_modules[aid] for aid in self.agent_ids]
        omega = StackedMLP.from_mlps([m.omega for m in modules])
        z = omega(self.layout.features(obs))  # z_i = omega_i(x_i)
        return self.conv(
            z,
            self.layout.position(obs),
            self.layout.velocity(obs),
            self.comm_radius,
            psi=StackedMLP.from_mlps([m.psi for m in modules]),
            phi=StackedMLP.from_mlps([m.phi for m in modules]),
        )

    def _joint_forward(
        self, batch: dict[str, dict[str, Any]], *, embeddings: bool
    ) -> dict[str, dict[str, Any]]:
        """Action distribution inputs per agent (and h_i as ``EMBEDDINGS`` if asked)."""
        h = self.joint_embeddings(batch)
        pi = StackedMLP.from_mlps([self._rl_modules[aid].pi for aid in self.agent_ids])
        dist_inputs = pi(h)  # Omega_i(h_i)
        out = {aid: {Columns.ACTION_DIST_INPUTS: dist_inputs[:, k]}
               for k, aid in enumerate(self.agent_ids)}
        if embeddings:  # the loss's value estimate Gamma_i(h_i) reads them
            for k, aid in enumerate(self.agent_ids):
                out[aid][Columns.EMBEDDINGS] = h[:, k]
        return out

    @override(MultiRLModule)
    def _forward_inference(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        with torch.no_grad():
            return self._joint_forward(batch, embeddings=False)

    @override(MultiRLModule)
    def _forward_exploration(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        with torch.no_grad():
            return self._joint_forward(batch, embeddings=False)

    @override(MultiRLModule)
    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        out = self._joint_forward(batch, embeddings=True)
        for mid in batch.keys() - set(self.agent_ids):
            out[mid] = self._rl_modules[mid].forward_train(batch[mid], **kwargs)
        return out

