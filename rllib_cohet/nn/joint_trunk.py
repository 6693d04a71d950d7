"""An agent's GNN trunk (omega_i, psi_i, phi_i) and Eq. 1 for all agents at once (no Ray).

:class:`~rllib_cohet.rl_modules.HetGPPOAgentModule` builds its trunks with
:func:`make_trunk`; :class:`~rllib_cohet.rl_modules.HetGPPOMultiRLModule` runs them jointly
with :func:`joint_trunk`. Both are plain torch, so the GPU check runs them without Ray.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import torch
from torch import nn

from rllib_cohet.nn.agent_mlp import StackedMLP, make_mlp
from rllib_cohet.nn.comm_graph import edge_dim

if TYPE_CHECKING:
    from rllib_cohet.envs.obs_layout import ObsLayout


class Trunk(NamedTuple):
    """One agent's GNN in front of a decoder: omega_i, psi_i and phi_i (``None``: no messages)."""

    omega: nn.Module
    psi: nn.Module
    phi: nn.Module | None


def make_trunk(
    layout: ObsLayout,
    *,
    hidden: Sequence[int],
    z_dim: int,
    h_dim: int,
    activation: str,
    node_velocity: bool,
    edge_distance: bool,
    message_passing: bool = True,
) -> Trunk:
    """omega_i ``X -> Z``, psi_i ``Z -> H`` and (with message passing) phi_i ``Z + E_d -> H``,
    built in that order (the order their initial weights are drawn in)."""
    hidden = tuple(hidden)
    x_dim = layout.feature_size(node_velocity)
    e_dim = edge_dim(layout.pos_dim, layout.vel_dim, edge_distance)
    omega = make_mlp(x_dim, hidden, z_dim, activation, activate_last=True)
    psi = make_mlp(z_dim, hidden, h_dim, activation)
    phi = make_mlp(z_dim + e_dim, hidden, h_dim, activation) if message_passing else None
    return Trunk(omega, psi, phi)


def joint_trunk(
    trunks: Sequence[Trunk],
    conv: nn.Module,
    layout: ObsLayout,
    obs: torch.Tensor,
    *,
    node_velocity: bool,
    comm_radius: float | None,
    index: torch.Tensor | None = None,
) -> torch.Tensor:
    """``h``, ``[B, n, S] -> [B, n, H]``: Eq. 1 for every agent of every row.

    Args:
        trunks: The n agents' trunks, in agent-axis order.
        conv: :class:`~rllib_cohet.nn.HetGPPOConv` (or :class:`~rllib_cohet.nn.SelfOnlyConv`).
        layout: The observation layout of ``obs``.
        obs: ``[B, n, S]`` every agent's observation, rows aligned.
        node_velocity: Whether x_i keeps the own velocity.
        comm_radius: The communication radius of Eq. 1's neighbourhoods.
        index: Parameter sharing: ``trunks`` are the slots of a parameter bank and agent
            ``k`` runs ``trunks[index[k]]`` (:meth:`StackedMLP.from_mlps`); ``None``: agent
            ``k`` runs ``trunks[k]``.
    """
    omega = StackedMLP.from_mlps([t.omega for t in trunks], index=index)
    x = layout.features(obs, keep_velocity=node_velocity)
    phi = [t.phi for t in trunks]
    return conv(
        omega(x),  # z_i = omega_i(x_i)
        layout.position(obs),
        layout.velocity(obs),
        comm_radius,
        psi=StackedMLP.from_mlps([t.psi for t in trunks], index=index),
        phi=None if phi[0] is None else StackedMLP.from_mlps(phi, index=index),
    )
