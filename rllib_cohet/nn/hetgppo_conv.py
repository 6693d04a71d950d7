"""The HetGPPO graph convolution (CoHet paper, Sec. 3.2, Eq. 1) as a PyG MessagePassing layer."""

from __future__ import annotations

import torch
from torch_geometric.nn import MessagePassing

from rllib_cohet.nn.agent_mlp import StackedMLP
from rllib_cohet.nn.comm_graph import build_comm_graph, edge_dim


class HetGPPOConv(MessagePassing):
    r"""The HetGPPO message-passing kernel with unshared, per-agent networks (Eq. 1):

    .. math::
        h_i = \psi_{\theta_i}(z_i) + \bigoplus_{j \in \mathcal{N}_i} \phi_{\theta_i}(z_j \| e_{ij})

    where :math:`z_i = \omega_{\theta_i}(x_i)` is agent :math:`i`'s embedding of its
    non-absolute features, :math:`e_{ij} = (p_j - p_i) \| (v_j - v_i)` (with ``edge_distance``:
    :math:`(p_j - p_i) \| \|p_j - p_i\| \| (v_j - v_i)`, the CoHet authors' edge features),
    :math:`\mathcal{N}_i = \{j \neq i : \|p_j - p_i\| \le r\}` for the communication radius
    :math:`r`, and :math:`\bigoplus` is a sum. Both :math:`\psi` and :math:`\phi` belong to the
    *receiver* :math:`i`: the message from :math:`j` is computed by :math:`i`'s network. Because
    only relative positions and velocities enter, :math:`h` is invariant to translations.

    The layer has no parameters: each agent owns its own :math:`\psi_i` and :math:`\phi_i`
    (e.g. :func:`make_mlp`, held by that agent's RLModule), and the caller passes them stacked
    for this call as :class:`StackedMLP` (``StackedMLP.from_mlps``), so gradients flow back to
    every agent's own parameters. All agents of all B environments run as one graph;
    :meth:`message` applies each edge's receiver network through
    :meth:`StackedMLP.forward_indexed`, so the cost is O(E), not the O(n * E) of running every
    agent's network over the whole graph. Construction is cheap (no parameters; PyG compiles its
    ``propagate`` template once per class), so a model can simply hold one instance.

    Shapes:
        - z ``[B, n, Z]``, pos ``[B, n, P]``, vel ``[B, n, V]`` -> h ``[B, n, H]``;
        - psi: ``n`` agents, ``Z -> H``; phi: ``n`` agents, ``Z + P + V -> H``
          (``Z + P + 1 + V -> H`` with ``edge_distance``).

    Args:
        edge_distance: Whether ``e_ij`` includes the distance ``||p_j - p_i||``.
    """

    # Argument types of the ``propagate`` that PyG generates from its jinja template. Without
    # this, PyG parses ``self.propagate(...)`` in ``forward`` and annotates every argument as a
    # Tensor, ``phi`` included (harmless in eager mode, but wrong).
    propagate_type = {
        "z": torch.Tensor, "e_ij": torch.Tensor, "agent": torch.Tensor, "phi": StackedMLP,
    }

    def __init__(self, edge_distance: bool = False) -> None:
        super().__init__(aggr="add", node_dim=0)
        self.edge_distance = bool(edge_distance)

    def check_shapes(
        self, z: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, psi: StackedMLP,
        phi: StackedMLP,
    ) -> None:
        """Raises ValueError unless the inputs and networks fit Eq. 1 (see class ``Shapes``)."""
        ok = z.dim() == 3 and pos.dim() == 3 and vel.dim() == 3
        ok = ok and pos.shape[:2] == z.shape[:2] == vel.shape[:2]
        if ok:
            n, zd = z.shape[1], z.shape[2]
            ev = edge_dim(pos.shape[2], vel.shape[2], self.edge_distance)
            ok = psi.n_agents == phi.n_agents == n and psi.in_dim == zd
            ok = ok and phi.in_dim == zd + ev and psi.out_dim == phi.out_dim
        if not ok:
            raise ValueError(
                "HetGPPOConv expects z [B, n, Z], pos [B, n, P], vel [B, n, V], psi with n "
                f"agents Z -> H and phi with n agents Z + {self._edge_text} -> H; got "
                f"z {tuple(z.shape)}, pos {tuple(pos.shape)}, vel {tuple(vel.shape)}, "
                f"psi (n_agents={psi.n_agents}, in_dim={psi.in_dim}, out_dim={psi.out_dim}), "
                f"phi (n_agents={phi.n_agents}, in_dim={phi.in_dim}, out_dim={phi.out_dim})"
            )

    def forward(
        self,
        z: torch.Tensor,
        pos: torch.Tensor,
        vel: torch.Tensor,
        comm_radius: float,
        psi: StackedMLP,
        phi: StackedMLP,
    ) -> torch.Tensor:
        """Eq. 1 for every agent of every environment: ``[B, n, Z] -> [B, n, H]``.

        Args:
            z: ``[B, n, Z]`` agent embeddings :math:`z_i`.
            pos: ``[B, n, P]`` absolute positions :math:`p_i`.
            vel: ``[B, n, V]`` absolute velocities :math:`v_i`.
            comm_radius: Communication radius (inclusive).
            psi: The agents' psi_i, stacked: ``n`` agents, ``Z -> H``.
            phi: The agents' phi_i, stacked: ``n`` agents, ``Z + P + V -> H``.

        Returns:
            ``[B, n, H]`` the GNN outputs :math:`h_i`.
        """
        self.check_shapes(z, pos, vel, psi, phi)
        b, n, _ = z.shape
        edge_index, e_ij = build_comm_graph(pos, vel, comm_radius, self.edge_distance)
        agent = torch.arange(n, device=z.device).repeat(b)  # node b * n + i is agent i
        sum_phi = self.propagate(
            edge_index, z=z.reshape(b * n, -1), e_ij=e_ij, agent=agent, phi=phi,
            size=(b * n, b * n),
        )
        return psi(z) + sum_phi.view(b, n, -1)  # Eq. 1

    def message(
        self, z_j: torch.Tensor, e_ij: torch.Tensor, agent_i: torch.Tensor, phi: StackedMLP
    ) -> torch.Tensor:
        """phi_i(z_j || e_ij) for every edge ``j -> i``, with the receiver's phi (Eq. 1).

        ``phi`` is not a tensor, so PyG passes it through ``propagate`` unchanged (it lifts only
        tensor arguments named ``*_i`` / ``*_j`` to edges).

        Args:
            z_j: ``[E, Z]`` sender embeddings.
            e_ij: ``[E, P + V]`` edge attributes.
            agent_i: ``[E]`` agent index of each edge's receiver.
            phi: The agents' phi_i, stacked.

        Returns:
            ``[E, H]`` messages.
        """
        return phi.forward_indexed(torch.cat([z_j, e_ij], dim=-1), agent_i)

    @property
    def _edge_text(self) -> str:
        return "P + 1 + V" if self.edge_distance else "P + V"

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(edge_distance={self.edge_distance})"


class SelfOnlyConv(torch.nn.Module):
    """Eq. 1 with communication off: ``h_i = psi_i(z_i)`` (no phi, no messages).

    The aggregation of the fair IPPO baseline: the HetGPPO agent network whose neighbourhoods
    are always empty, so each agent's h_i depends on its own observation only. Same call as
    :class:`HetGPPOConv` (``pos``, ``vel``, ``comm_radius`` and ``phi`` are ignored), so one
    joint forward runs either. No parameters.
    """

    def forward(
        self,
        z: torch.Tensor,
        pos: torch.Tensor,
        vel: torch.Tensor,
        comm_radius: float,
        psi: StackedMLP,
        phi: StackedMLP | None = None,
    ) -> torch.Tensor:
        """``[B, n, Z] -> [B, n, H]``: every agent's own psi_i on its own z_i."""
        if z.dim() != 3 or psi.n_agents != z.shape[1] or psi.in_dim != z.shape[2]:
            raise ValueError(
                f"SelfOnlyConv expects z [B, n, Z] and psi with n agents Z -> H; got z "
                f"{tuple(z.shape)}, psi (n_agents={psi.n_agents}, in_dim={psi.in_dim})"
            )
        return psi(z)
