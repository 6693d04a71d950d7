"""Agent i's HetGPPO networks as an RLModule (one per agent: unshared parameters).

The paper's networks for agent i (Sec. 3.2 and Algorithm 1):

- omega_i, the encoder: ``z_i = omega_i(x_i)`` on the non-absolute features x_i;
- psi_i and phi_i, the message-passing MLPs of Eq. 1:
  ``h_i = psi_i(z_i) + sum_{j in N_i} phi_i(z_j || e_ij)``;
- Omega_i, the policy decoder: a diagonal Gaussian over the action, from h_i;
- Gamma_i, the value decoder: ``V_i = Gamma_i(h_i)`` (Learner only).

The joint, batched forward over all agents lives in
:class:`~rllib_cohet.rl_modules.hetgppo_multi_rl_module.HetGPPOMultiRLModule`. This module
alone is what one deployed agent runs (decentralised execution): :meth:`embed` gives the
message z_i it broadcasts, and :meth:`aggregate` turns the messages it receives into h_i with
its own psi_i and phi_i only. ``forward_inference`` on this module alone is an agent with no
neighbour in range (``h_i = psi_i(z_i)``).
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, ValueFunctionAPI
from ray.rllib.core.rl_module.torch import TorchRLModule
from ray.rllib.models.torch.torch_distributions import TorchDiagGaussian
from ray.rllib.utils.annotations import override

from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.nn import make_mlp

#: model_config defaults (our choice; the paper gives no sizes). One hidden layer of 128 per
#: MLP keeps a 45-epoch iteration within budget on 2 cores; the reference code used 2x128
#: message MLPs.
HETGPPO_DEFAULTS: dict[str, Any] = {
    "hidden": (128,),  # hidden widths of every MLP (omega, psi, phi, Omega, Gamma)
    "z_dim": 64,  # size of z_i, the message an agent broadcasts
    "h_dim": 64,  # size of h_i, the GNN output both decoders read
    "activation": "tanh",
    "comm_radius": 0.45,  # communication radius of N_i (overridden per scenario in config)
    # whether the scenario obs starts with the agent's pos, vel (dropped from x_i); checked
    # on the real scenario when the run is built (rllib_cohet.envs.scenario_probe)
    "state_prefix": True,
}


class HetGPPOAgentModule(TorchRLModule, ValueFunctionAPI, InferenceOnlyAPI):
    """omega_i, psi_i, phi_i, Omega_i and Gamma_i of one agent.

    ``model_config`` keys: see :data:`HETGPPO_DEFAULTS`.
    """

    @override(TorchRLModule)
    def setup(self) -> None:
        # RLlib adds its own default keys to model_config; ours are read, the rest ignored
        # (user-given keys are validated where the config is built).
        cfg = {k: self.model_config.get(k, v) for k, v in HETGPPO_DEFAULTS.items()}
        self.layout = ObsLayout.from_size(
            self.observation_space.shape[0], state_prefix=bool(cfg["state_prefix"])
        )
        self.comm_radius = float(cfg["comm_radius"])
        hidden, act = tuple(cfg["hidden"]), cfg["activation"]
        z_dim, h_dim = cfg["z_dim"], cfg["h_dim"]
        edge_dim = self.layout.pos_dim + self.layout.vel_dim
        act_dim = self.action_space.shape[0]
        self.omega = make_mlp(self.layout.feature_dim, hidden, z_dim, act, activate_last=True)
        self.psi = make_mlp(z_dim, hidden, h_dim, act)
        self.phi = make_mlp(z_dim + edge_dim, hidden, h_dim, act)
        self.pi = make_mlp(h_dim, hidden, 2 * act_dim, act)  # Omega_i: mean and log-std
        if not self.inference_only:
            self.vf = make_mlp(h_dim, hidden, 1, act)  # Gamma_i

    # ---------------------------------------------------------------- decentralised agent

    def embed(self, obs: torch.Tensor) -> torch.Tensor:
        """``z_i = omega_i(x_i)``: ``[..., S] -> [..., Z]`` (the message this agent sends)."""
        return self.omega(self.layout.features(obs))

    def aggregate(
        self, z_i: torch.Tensor, z_j: torch.Tensor, e_ij: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """Eq. 1 with this agent's own psi_i and phi_i, from the messages it received.

        Args:
            z_i: ``[B, Z]`` own embedding.
            z_j: ``[B, K, Z]`` embeddings received from K other agents.
            e_ij: ``[B, K, P + V]`` their position and velocity relative to this agent.
            mask: ``[B, K]`` bool, which of the K are neighbours (within ``comm_radius``).

        Returns:
            ``h_i``, ``[B, H]``.
        """
        messages = self.phi(torch.cat([z_j, e_ij], dim=-1)) * mask.unsqueeze(-1)
        return self.psi(z_i) + messages.sum(dim=1)  # Eq. 1

    # ---------------------------------------------------------------- RLModule API

    @override(TorchRLModule)
    def _forward(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        h = self.psi(self.embed(batch[Columns.OBS]))  # Eq. 1 with no neighbour in range
        return {Columns.ACTION_DIST_INPUTS: self.pi(h), Columns.EMBEDDINGS: h}

    @override(ValueFunctionAPI)
    def compute_values(
        self, batch: dict[str, Any], embeddings: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``V_i = Gamma_i(h_i)``: ``[B, H] -> [B]``.

        ``h_i`` depends on the neighbours, so it must come from the joint forward: as
        ``embeddings`` (the loss passes the train forward's) or as the batch's
        ``Columns.EMBEDDINGS`` column (written before GAE by
        :class:`~rllib_cohet.connectors.AddJointEmbeddings`).
        """
        if embeddings is None:
            if Columns.EMBEDDINGS not in batch:
                raise ValueError(
                    "HetGPPO values need the GNN output h_i of the joint forward: pass "
                    "embeddings=, or add the AddJointEmbeddings learner connector before GAE."
                )
            embeddings = batch[Columns.EMBEDDINGS]
        return self.vf(embeddings).squeeze(-1)

    @override(InferenceOnlyAPI)
    def get_non_inference_attributes(self) -> list[str]:
        return ["vf"]

    @override(TorchRLModule)
    def get_train_action_dist_cls(self) -> type[TorchDiagGaussian]:
        return TorchDiagGaussian

    @override(TorchRLModule)
    def get_exploration_action_dist_cls(self) -> type[TorchDiagGaussian]:
        return TorchDiagGaussian

    @override(TorchRLModule)
    def get_inference_action_dist_cls(self) -> type[TorchDiagGaussian]:
        return TorchDiagGaussian
