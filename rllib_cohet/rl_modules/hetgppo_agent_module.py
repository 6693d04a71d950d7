"""Agent i's HetGPPO networks as an RLModule (one per agent: unshared parameters).

The paper's networks for agent i (Sec. 3.2 and Algorithm 1):

- omega_i, the encoder: ``z_i = omega_i(x_i)`` on the non-absolute features x_i;
- psi_i and phi_i, the message-passing MLPs of Eq. 1:
  ``h_i = psi_i(z_i) + sum_{j in N_i} phi_i(z_j || e_ij)``;
- Omega_i, the policy decoder: a diagonal Gaussian over the action, from h_i;
- Gamma_i, the value decoder: ``V_i = Gamma_i(h_i)`` (Learner only); with
  ``critic: separate`` it reads h_i from a second GNN trunk of the agent's own (Learner only).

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
from ray.rllib.core.distribution.torch.torch_distribution import TorchDiagGaussian
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, ValueFunctionAPI
from ray.rllib.core.rl_module.torch import TorchRLModule
from ray.rllib.utils.annotations import override

from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.nn import make_mlp
from rllib_cohet.nn.joint_trunk import Trunk, make_trunk
from rllib_cohet.settings import HetGPPOSettings


class HetGPPOAgentModule(TorchRLModule, ValueFunctionAPI, InferenceOnlyAPI):
    """omega_i, psi_i, phi_i, Omega_i and Gamma_i of one agent.

    ``model_config`` keys: :class:`~rllib_cohet.settings.HetGPPOSettings`. With
    ``critic: separate`` the value has its own trunk ``vf_omega``, ``vf_psi``, ``vf_phi``
    (same sizes), so ``V_i = Gamma_i(h_i^V)`` with h_i^V from Eq. 1 on the value trunk's
    networks; the policy loss then cannot move the value's parameters, nor the value loss the
    policy's.
    """

    #: Whether agents exchange messages (phi_i exists). The fair IPPO subclass sets False.
    message_passing: bool = True

    @override(TorchRLModule)
    def setup(self) -> None:
        # RLlib adds its own default keys to model_config; ours are read, the rest ignored
        # (user-given keys are validated with the run's settings).
        cfg = HetGPPOSettings.from_model_config(self.model_config)
        # The builder adds the env's observation layout and, with messages, comm_radius.
        self.layout = ObsLayout.for_space(self.model_config["obs_layout"],
                                          self.observation_space)
        self.comm_radius = (float(self.model_config["comm_radius"]) if self.message_passing
                            else None)
        self.critic_mode = cfg.critic
        self.node_velocity = bool(cfg.node_velocity)
        self.edge_distance = bool(cfg.edge_distance)
        act_dim = self.action_space.shape[0]
        # Built in this order, so the default (shared critic) draws its initial weights
        # exactly as before the options existed.
        self.omega, self.psi, self.phi = self._make_trunk(cfg)
        self.pi = make_mlp(cfg.h_dim, cfg.hidden, 2 * act_dim, cfg.activation)  # Omega_i
        if not self.inference_only:
            if self.critic_mode == "separate":
                self.vf_omega, self.vf_psi, self.vf_phi = self._make_trunk(cfg)
            self.vf = make_mlp(cfg.h_dim, cfg.hidden, 1, cfg.activation)  # Gamma_i

    def _make_trunk(self, cfg: HetGPPOSettings) -> Trunk:
        """omega_i, psi_i and (with message passing) phi_i, as the model config sizes them."""
        return make_trunk(
            self.layout, hidden=tuple(cfg.hidden), z_dim=cfg.z_dim, h_dim=cfg.h_dim,
            activation=cfg.activation, node_velocity=self.node_velocity,
            edge_distance=self.edge_distance, message_passing=self.message_passing,
        )

    def trunk(self, part: str = "policy") -> Trunk:
        """The networks computing the h_i that ``part`` ("policy" or "value") decodes."""
        if part == "value" and self.critic_mode == "separate":
            return Trunk(self.vf_omega, self.vf_psi, self.vf_phi)
        if part not in ("policy", "value"):
            raise ValueError(f"trunk part must be 'policy' or 'value', got {part!r}")
        return Trunk(self.omega, self.psi, self.phi)

    # ---------------------------------------------------------------- decentralised agent

    def node_features(self, obs: torch.Tensor) -> torch.Tensor:
        """x_i: ``[..., S] -> [..., X]`` (absolute position trimmed; velocity per option)."""
        return self.layout.features(obs, keep_velocity=self.node_velocity)

    def embed(self, obs: torch.Tensor) -> torch.Tensor:
        """``z_i = omega_i(x_i)``: ``[..., S] -> [..., Z]`` (the message this agent sends)."""
        return self.omega(self.node_features(obs))

    def aggregate(
        self, z_i: torch.Tensor, z_j: torch.Tensor, e_ij: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """Eq. 1 with this agent's own psi_i and phi_i, from the messages it received.

        Args:
            z_i: ``[B, Z]`` own embedding.
            z_j: ``[B, K, Z]`` embeddings received from K other agents.
            e_ij: ``[B, K, E_d]`` their relative position (and distance, with
                ``edge_distance``) and velocity (:func:`rllib_cohet.nn.edge_features`).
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

        ``h_i`` (the value trunk's: the policy's with a shared critic) depends on the
        neighbours, so it must come from the joint forward: as ``embeddings`` (the loss passes
        the train forward's) or as the batch's ``Columns.EMBEDDINGS`` column (written before
        GAE by :class:`~rllib_cohet.connectors.AddJointEmbeddings`).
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
        return ["vf", "vf_omega", "vf_psi", "vf_phi"] if self.critic_mode == "separate" else ["vf"]

    @override(TorchRLModule)
    def get_train_action_dist_cls(self) -> type[TorchDiagGaussian]:
        return TorchDiagGaussian

    @override(TorchRLModule)
    def get_exploration_action_dist_cls(self) -> type[TorchDiagGaussian]:
        return TorchDiagGaussian

    @override(TorchRLModule)
    def get_inference_action_dist_cls(self) -> type[TorchDiagGaussian]:
        return TorchDiagGaussian


class IPPOAgentModule(HetGPPOAgentModule):
    """The fair IPPO agent: the HetGPPO network with communication off.

    Same omega_i, psi_i, Omega_i, Gamma_i (same sizes, node features and critic option) but no
    phi_i: ``h_i = psi_i(z_i)`` from the agent's own features only (Eq. 1 with ``N_i`` always
    empty), as the CoHet authors' IPPO baseline. Run jointly by
    :class:`~rllib_cohet.rl_modules.IPPOMultiRLModule`.
    """

    message_passing = False

    @override(HetGPPOAgentModule)
    def aggregate(
        self, z_i: torch.Tensor, z_j: torch.Tensor, e_ij: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """``h_i = psi_i(z_i)``: whatever this agent receives is ignored."""
        return self.psi(z_i)
