"""The joint HetGPPO forward over all agents: encoders, message passing, decoders.

One call runs every agent's networks for every sub-env, batched across agents: each layer
runs all agents at once on their parameters stacked (:class:`~rllib_cohet.nn.StackedMLP`;
the agents' own parameters, shared as the rows of one leaf per layer, so gradients reach
each agent's own RLModule), and the graph of all sub-envs is one PyG message-passing call
(:class:`~rllib_cohet.nn.HetGPPOConv`). No agent runs its network over
the whole graph to keep one node. Gradients of agent i's loss reach agent j's encoder
through z_j (differentiable communication).

**Parameter sharing** (``policy.sharing: all``, HomGPPO; ``policy.groups``: by type):
``model_config["share_groups"]`` lists groups of agents that share one set of parameters.
Every agent keeps its own RLModule (its own batch, loss, metrics and checkpoint entry), but
the joint forward runs every agent of a group on the parameters of the group's first agent,
its *owner*: the owners' MLPs are the slots of the stacked parameter bank and an index maps
agent -> slot (:meth:`StackedMLP.from_mlps` with ``index``), so the forward stays batched
and each owner's gradient is the sum of its group's. The other agents' parameters get no
gradient; :meth:`tie_shared_parameters` copies the owners' values into them (at setup and
after every update), so each agent's module alone (export, SND, decentralised execution)
is the group's network. Without groups none of this runs: the forward is the unshared one.

RLlib's base MultiRLModule calls each sub-module on its own; this class overrides
``_forward_inference``, ``_forward_exploration`` and ``_forward_train`` with the joint
forward. Every agent's batch must be present and row-aligned (row r of every agent: the same
sub-env at the same timestep), which the batched EnvRunner and
:class:`~rllib_cohet.learners.AlignedPPOTorchLearner` guarantee.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModule
from ray.rllib.utils.annotations import override

from rllib_cohet.nn import HetGPPOConv, SelfOnlyConv, StackedMLP
from rllib_cohet.nn.joint_trunk import joint_trunk
from rllib_cohet.rl_modules.hetgppo_agent_module import HetGPPOAgentModule


class HetGPPOMultiRLModule(MultiRLModule):
    """All agents' :class:`HetGPPOAgentModule` s, run jointly.

    With ``critic: separate`` the train forward also runs every agent's value trunk (a second
    joint Eq. 1 with the value's own omega, psi, phi) and returns its h_i as
    ``Columns.EMBEDDINGS``, the input of ``Gamma_i``.
    """

    @override(MultiRLModule)
    def setup(self) -> None:
        super().setup()
        # The agents in agent-axis order (model_config["agent_ids"], the env's); other
        # modules (e.g. CoHet's learner-only dynamics models) run alone.
        self.agent_ids = list((self.model_config or {}).get("agent_ids", ()))
        if not self.agent_ids or not all(
            aid in self and isinstance(self[aid], HetGPPOAgentModule) for aid in self.agent_ids
        ):
            raise ValueError(
                "HetGPPOMultiRLModule needs model_config['agent_ids'] (the env's agent order), "
                f"each a HetGPPOAgentModule; got {self.model_config!r} and modules "
                f"{sorted(self.keys())}.")
        modules = [self[aid] for aid in self.agent_ids]
        shared = {(m.layout, m.comm_radius, m.node_velocity, m.edge_distance) for m in modules}
        if len(shared) != 1:
            raise ValueError(
                "All agents must share one observation layout, comm_radius, node_velocity and "
                f"edge_distance; got {sorted(shared, key=str)}."
            )
        ((self.layout, self.comm_radius, self.node_velocity, edge_distance),) = shared
        self.conv = self.make_conv(edge_distance)
        self._setup_sharing(list((self.model_config or {}).get("share_groups") or ()))

    def _setup_sharing(self, groups: list[list[str]]) -> None:
        """The owners (slots) and the agent -> slot index of ``share_groups``."""
        owner = {aid: aid for aid in self.agent_ids}
        for group in groups:
            bad = [aid for aid in group if aid not in owner or owner[aid] != aid]
            if bad or len(set(group)) != len(group) or len(group) < 2:
                raise ValueError(
                    f"share_groups must be disjoint groups of 2 or more of {self.agent_ids}; "
                    f"got {groups}")
            for aid in group:
                owner[aid] = group[0]
        #: Agent id -> the agent whose parameters it runs (itself when unshared).
        self.owner = owner
        #: The slots of the parameter bank: the agents that own parameters, in agent order.
        self.owners = [aid for aid in self.agent_ids if owner[aid] == aid]
        self._slot_index = (torch.tensor([self.owners.index(owner[aid])
                                          for aid in self.agent_ids]) if groups else None)
        self._slot_index_on: dict[torch.device, torch.Tensor] = {}
        self.tie_shared_parameters()

    @property
    def shares_parameters(self) -> bool:
        """Whether some agents share parameters (``share_groups`` given)."""
        return self._slot_index is not None

    def _slot_agents(self) -> list[str]:
        """The agents whose networks fill the stack's slots: every agent, or (sharing) each
        group's owner."""
        return list(self.agent_ids if self._slot_index is None else self.owners)

    def _slots_on(self, device: torch.device) -> torch.Tensor | None:
        """The agent -> slot index on ``device`` (``None``: every agent its own slot)."""
        if self._slot_index is None:
            return None
        index = self._slot_index_on.get(device)
        if index is None:
            index = self._slot_index_on[device] = self._slot_index.to(device)
        return index

    def stacked(self, network: Callable[[Any], torch.nn.Module]) -> StackedMLP:
        """``network(agent module)`` of every agent, stacked in agent order (shared: each
        agent runs its owner's, gathered from the owners' stack)."""
        mlps = [network(self[aid]) for aid in self._slot_agents()]
        return StackedMLP.from_mlps(mlps, index=self._slots_on(next(mlps[0].parameters()).device))

    def loss_weights(self) -> dict[str, float]:
        """Agent id -> the weight of its loss: ``1 / |group|`` for shared agents, so an
        owner's gradient is that of the mean loss over all its group's rows (one module fed
        every agent's rows); unshared agents are absent (weight 1)."""
        size: dict[str, int] = {}
        for aid in self.agent_ids:
            size[self.owner[aid]] = size.get(self.owner[aid], 0) + 1
        return {aid: 1.0 / size[self.owner[aid]] for aid in self.agent_ids
                if size[self.owner[aid]] > 1}

    def tie_shared_parameters(self) -> None:
        """Copies every owner's parameters into the other agents of its group (no-op
        without sharing)."""
        if self._slot_index is None:
            return
        dst, src = [], []
        for aid in self.agent_ids:
            if self.owner[aid] != aid:
                mine = list(self[aid].parameters())
                theirs = list(self[self.owner[aid]].parameters())
                dst += mine
                src += theirs
        with torch.no_grad():
            torch._foreach_copy_(dst, src)

    def make_conv(self, edge_distance: bool) -> torch.nn.Module:
        """The aggregation of Eq. 1 (the fair IPPO's subclass returns one without messages)."""
        return HetGPPOConv(edge_distance=edge_distance)

    def _stack(self, batch: dict[str, dict[str, Any]]) -> torch.Tensor:
        """``[B, n, S]``: every agent's observations, in agent order (rows aligned)."""
        missing = [aid for aid in self.agent_ids if aid not in batch]
        if missing:
            raise ValueError(f"The joint forward needs every agent's batch; missing {missing}.")
        return torch.stack([batch[aid][Columns.OBS] for aid in self.agent_ids], dim=1)

    def _trunk_output(self, obs: torch.Tensor, part: str) -> torch.Tensor:
        """``[B, n, S] -> [B, n, H]``: Eq. 1 on every agent's ``part`` ("policy"/"value") trunk."""
        trunks = [self[aid].trunk(part) for aid in self._slot_agents()]
        return joint_trunk(trunks, self.conv, self.layout, obs,
                           node_velocity=self.node_velocity, comm_radius=self.comm_radius,
                           index=self._slots_on(next(trunks[0].omega.parameters()).device))

    @property
    def separate_critic(self) -> bool:
        """Whether the value reads its own trunk's h_i (``critic: separate``)."""
        return self[self.agent_ids[0]].critic_mode == "separate"

    def joint_embeddings(self, batch: dict[str, dict[str, Any]]) -> torch.Tensor:
        """``h``, ``[B, n, H]``: Eq. 1 for every agent of every row (the policy's trunk).

        Args:
            batch: ``{agent_id: {Columns.OBS: [B, S]}}`` for every agent, rows aligned.
        """
        return self._trunk_output(self._stack(batch), "policy")

    def joint_value_embeddings(self, batch: dict[str, dict[str, Any]]) -> torch.Tensor:
        """``[B, n, H]``: the h_i that ``Gamma_i`` reads (the policy's, unless separate)."""
        return self._trunk_output(self._stack(batch), "value")

    def _joint_forward(
        self, batch: dict[str, dict[str, Any]], *, embeddings: bool
    ) -> dict[str, dict[str, Any]]:
        """Action distribution inputs per agent (and the value's h_i as ``EMBEDDINGS``)."""
        obs = self._stack(batch)
        h = self._trunk_output(obs, "policy")
        pi = self.stacked(lambda m: m.pi)
        # Per-agent columns by one unbind (its backward stacks the agents' gradients; indexing
        # each agent's column instead allocates and fills a zero [B, n, D] tensor per agent).
        dist_inputs = pi(h).unbind(1)  # Omega_i(h_i)
        out = {aid: {Columns.ACTION_DIST_INPUTS: dist_inputs[k]}
               for k, aid in enumerate(self.agent_ids)}
        if embeddings:  # the loss's value estimate Gamma_i(h_i) reads them
            h_v = (self._trunk_output(obs, "value") if self.separate_critic else h).unbind(1)
            for k, aid in enumerate(self.agent_ids):
                out[aid][Columns.EMBEDDINGS] = h_v[k]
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
            out[mid] = self[mid].forward_train(batch[mid], **kwargs)
        return out



class IPPOMultiRLModule(HetGPPOMultiRLModule):
    """The fair IPPO: all agents' :class:`IPPOAgentModule` s, run jointly, without messages.

    The same batched forward as HetGPPO (stacked per-agent MLPs, one call for all agents),
    with Eq. 1's aggregation replaced by ``h_i = psi_i(z_i)``
    (:class:`~rllib_cohet.nn.SelfOnlyConv`): no agent's output depends on another's input.
    """

    @override(HetGPPOMultiRLModule)
    def make_conv(self, edge_distance: bool) -> torch.nn.Module:
        return SelfOnlyConv()
