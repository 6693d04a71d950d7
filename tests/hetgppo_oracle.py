"""Slow, literal Eq. 1 with one Python loop per environment, receiver and sender: the test oracle.

Runs each agent's own ``nn.Sequential`` (as :func:`rllib_cohet.nn.make_mlp` builds them) on one
vector at a time; nothing is stacked or batched.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def hetgppo_loop(
    psi_mlps: Sequence[nn.Module],
    phi_mlps: Sequence[nn.Module],
    z: torch.Tensor,
    pos: torch.Tensor,
    vel: torch.Tensor,
    comm_radius: float,
    edge_distance: bool = False,
) -> torch.Tensor:
    """h_i = psi_i(z_i) + sum_{j in N_i} phi_i(z_j || e_ij), one agent at a time.

    ``e_ij = (p_j - p_i) || (v_j - v_i)``, or ``(p_j - p_i) || ||p_j - p_i|| || (v_j - v_i)``
    with ``edge_distance``.

    Args:
        psi_mlps: Agent ``i``'s psi_i, ``[Z] -> [H]``, for each ``i``.
        phi_mlps: Agent ``i``'s phi_i, ``[Z + P (+ 1) + V] -> [H]``, for each ``i``.
        z: ``[B, n, Z]``.
        pos: ``[B, n, P]``.
        vel: ``[B, n, V]``.
        comm_radius: Communication radius (inclusive).
        edge_distance: Whether e_ij holds the distance.

    Returns:
        ``[B, n, H]``.
    """
    b_size, n, _ = z.shape
    rows = []
    for b in range(b_size):
        h_b = []
        for i in range(n):
            h_i = psi_mlps[i](z[b, i])
            for j in range(n):
                dist = torch.linalg.vector_norm(pos[b, j] - pos[b, i])
                if j == i or dist > comm_radius:
                    continue
                extra = [dist.reshape(1)] if edge_distance else []
                e_ij = torch.cat([pos[b, j] - pos[b, i], *extra, vel[b, j] - vel[b, i]])
                h_i = h_i + phi_mlps[i](torch.cat([z[b, j], e_ij]))
            h_b.append(h_i)
        rows.append(torch.stack(h_b))
    return torch.stack(rows)
