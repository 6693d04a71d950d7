"""The communication graph of Eq. 1 for a batch of environments: neighbourhoods N_i and e_ij.

Agent ``j`` is a neighbour of agent ``i`` (``j in N_i``) when ``j != i`` and
``||p_j - p_i|| <= comm_radius``; the edge ``j -> i`` carries ``e_ij = (p_j - p_i) || (v_j - v_i)``
(the paper's Eq. 1), or ``(p_j - p_i) || ||p_j - p_i|| || (v_j - v_i)`` with ``edge_distance``
(the CoHet authors' edge features, in their order).
The B environments of a batch are one disconnected graph whose node ``b * n + i`` is agent ``i``
of environment ``b``, the layout PyG's ``radius_graph(pos, r, batch)`` produces.

We do not call ``torch_geometric.nn.radius_graph``: in torch-geometric 2.8 it needs pyg-lib or
torch-cluster, compiled extensions this project does not install (it raises ImportError
without them). A dense ``[B, n, n]`` distance mask is exact, vectorised and cheap for the
handful of agents per environment here; its O(B * n^2) cost is also the worst-case edge count.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class CommGraph(NamedTuple):
    """Edges of the batched communication graph.

    Attributes:
        edge_index: ``[2, E]``; row 0 the source node ``b * n + j``, row 1 the target node
            ``b * n + i`` (PyG's ``source_to_target`` flow), sorted by target.
        e_ij: ``[E, P + V]`` edge attributes ``(p_j - p_i) || (v_j - v_i)`` (``[E, P + 1 + V]``
            with the distance, see :func:`edge_features`).
    """

    edge_index: torch.Tensor
    e_ij: torch.Tensor


def neighbour_mask(pos: torch.Tensor, comm_radius: float) -> torch.Tensor:
    """Which agents hear which: ``[B, n, P] -> [B, n, n]``.

    Args:
        pos: ``[B, n, P]`` absolute agent positions.
        comm_radius: Communication radius; a pair exactly ``comm_radius`` apart is connected.

    Returns:
        ``[B, n, n]`` bool, ``mask[b, i, j]`` true iff ``j in N_i`` (never on the diagonal).
    """
    if pos.dim() != 3:
        raise ValueError(f"pos must have shape [B, n, P], got {tuple(pos.shape)}")
    if not comm_radius >= 0:
        raise ValueError(f"comm_radius must be a non-negative number, got {comm_radius}")
    p_ij = pos[:, None, :, :] - pos[:, :, None, :]  # [B, i, j, P]: p_j - p_i
    mask = torch.linalg.vector_norm(p_ij, dim=-1) <= comm_radius
    eye = torch.eye(pos.shape[1], dtype=torch.bool, device=pos.device)
    return mask & ~eye


def radius_edges(pos: torch.Tensor, comm_radius: float) -> torch.Tensor:
    """Edges ``j -> i`` for every ``j in N_i``: ``[B, n, P] -> [2, E]`` over nodes ``b * n + i``.

    Args:
        pos: ``[B, n, P]`` absolute agent positions.
        comm_radius: Communication radius (inclusive).

    Returns:
        ``[2, E]`` long tensor, row 0 sources, row 1 targets, sorted by target.
    """
    n = pos.shape[1] if pos.dim() == 3 else 0
    b, i, j = neighbour_mask(pos, comm_radius).nonzero(as_tuple=True)
    return torch.stack([b * n + j, b * n + i])


def edge_features(p_ij: torch.Tensor, v_ij: torch.Tensor, distance: bool = False) -> torch.Tensor:
    """``e_ij`` from the relative position and velocity: ``[..., P], [..., V] -> [..., E_d]``.

    Args:
        p_ij: ``[..., P]`` relative positions ``p_j - p_i``.
        v_ij: ``[..., V]`` relative velocities ``v_j - v_i``.
        distance: Insert ``||p_j - p_i||`` after ``p_j - p_i`` (``E_d = P + 1 + V``).

    Returns:
        ``(p_j - p_i) || (v_j - v_i)`` (``E_d = P + V``), or with the distance between them.
    """
    parts = [p_ij, torch.linalg.vector_norm(p_ij, dim=-1, keepdim=True)] if distance else [p_ij]
    return torch.cat([*parts, v_ij], dim=-1)


def edge_dim(pos_dim: int, vel_dim: int, distance: bool = False) -> int:
    """Size of ``e_ij``: ``P + V``, plus one with ``distance``."""
    return pos_dim + vel_dim + int(distance)


def build_comm_graph(
    pos: torch.Tensor, vel: torch.Tensor, comm_radius: float, edge_distance: bool = False
) -> CommGraph:
    """Edges and edge attributes of Eq. 1: ``[B, n, P], [B, n, V] -> [2, E], [E, P + V]``.

    Args:
        pos: ``[B, n, P]`` absolute agent positions.
        vel: ``[B, n, V]`` absolute agent velocities.
        comm_radius: Communication radius (inclusive).
        edge_distance: Add ``||p_j - p_i||`` to ``e_ij`` (see :func:`edge_features`).

    Returns:
        The :class:`CommGraph` with ``edge_index`` and ``e_ij = (p_j - p_i) || (v_j - v_i)``.
    """
    if pos.dim() != 3 or vel.dim() != 3 or pos.shape[:2] != vel.shape[:2]:
        raise ValueError(
            f"pos and vel must have shapes [B, n, P] and [B, n, V] with the same B and n, "
            f"got pos {tuple(pos.shape)} and vel {tuple(vel.shape)}"
        )
    edge_index = radius_edges(pos, comm_radius)
    src, dst = edge_index
    p, v = pos.reshape(-1, pos.shape[-1]), vel.reshape(-1, vel.shape[-1])
    e_ij = edge_features(p[src] - p[dst], v[src] - v[dst], edge_distance)
    return CommGraph(edge_index, e_ij)
