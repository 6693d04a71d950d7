"""The CoHet intrinsic reward (paper Sec. 4, Eqs. 3-6) as a pure, batched torch function.

For agent ``i`` at time ``t``, with ``N_i = N_i^t ∩ N_i^{t+1}`` the agents ``j != i`` within
``comm_radius`` of ``i`` at both ``t`` and ``t+1``::

    d(i, j)    = ||p_i^t - p_j^t||^-1                                   (Eq. 3)
    w_j        = d(i, j) / sum_{k in N_i} d(i, k)                       (Eq. 4)
    ô_{j,i}^t  = f_j(o_i^t, a_i^t)                                      (Eq. 5)
    r_int_i^t  = - sum_{j in N_i} w_j * err(o_i^{t+1}, ô_{j,i}^t)       (Eq. 6, CoHet_team)
    r_int_i^t  = - err(o_i^{t+1}, ô_{i,i}^t)                            (CoHet_self)

Choices where the paper and the authors' public reference code differ, or both are silent:

- Error term. The paper writes a norm (Eq. 6), so ``error="l2"`` (Euclidean norm over the
  observation dims) is the default. The reference code uses the mean squared error over the
  observation dims; it is available as ``error="mse"``.
- Coincident agents. Eq. 3 is 1/0 for two agents at the same position and the reference code
  does not guard it (inf/NaN rewards). Here the distance is clamped below by :data:`DIST_EPS`
  before inverting, so ``d <= 1 / DIST_EPS``: two coincident neighbours split the weight
  evenly, and a coincident neighbour next to one at distance 1 gets ``1e6 / (1e6 + 1)`` of it.
  Weights are computed in at least float32, so ``1 / DIST_EPS`` cannot overflow float16.
- No neighbours. ``N_i`` empty gives ``r_int_i = 0`` exactly in the team variant (as in the
  reference code). Predictions by agents outside ``N_i`` are masked out (selected away, not
  multiplied by 0), so they may hold anything, NaN included.
"""

from __future__ import annotations

import torch

from rllib_cohet.nn.comm_graph import neighbour_mask as _comm_neighbour_mask

DIST_EPS = 1e-6
"""Lower bound on the distance in Eq. 3 (our choice; the paper and reference code have none)."""

VARIANTS = ("team", "self")
ERRORS = ("l2", "mse")


def _check_radius(comm_radius: float) -> None:
    if not comm_radius > 0:
        raise ValueError(f"comm_radius must be > 0, got {comm_radius!r}")


def _pairwise_dist(pos: torch.Tensor) -> torch.Tensor:
    """``||p_i - p_j||`` for all pairs, ``[B, n, P] -> [B, n, n]`` (exact zeros on the diagonal)."""
    return (pos.unsqueeze(2) - pos.unsqueeze(1)).norm(dim=-1)


def _error(diff: torch.Tensor, error: str) -> torch.Tensor:
    """``err`` of Eq. 6 over the last dim: Euclidean norm (``"l2"``) or mean square (``"mse"``)."""
    return diff.norm(dim=-1) if error == "l2" else diff.square().mean(dim=-1)


def neighbour_mask(pos: torch.Tensor, comm_radius: float) -> torch.Tensor:
    """Communication neighbourhood ``N_i^t``: ``j != i`` with ``||p_i^t - p_j^t|| <= comm_radius``.

    :func:`rllib_cohet.nn.comm_graph.neighbour_mask` (the graph of Eq. 1), with the stricter
    ``comm_radius > 0`` this module requires.

    Args:
        pos: Positions ``p^t``, ``[B, n, P]``.
        comm_radius: Communication radius, > 0.

    Returns:
        ``[B, n, n]`` bool, ``mask[b, i, j]`` true iff ``j`` is in ``N_i^t``; the diagonal is false.
    """
    _check_radius(comm_radius)
    return _comm_neighbour_mask(pos, comm_radius)


def neighbour_weights(pos: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Normalised inverse-distance weights (Eqs. 3-4) over the neighbours in ``mask``.

    ``d(i, j) = 1 / max(||p_i - p_j||, DIST_EPS)`` (Eq. 3, guarded) and
    ``w[b, i, j] = d(i, j) / sum_{k : mask[b, i, k]} d(i, k)`` (Eq. 4). Each row with at least one
    neighbour sums to 1; a row without neighbours is all zeros.

    Args:
        pos: Positions at time ``t``, ``[B, n, P]``.
        mask: Neighbourhood ``N_i`` (``N_i^t ∩ N_i^{t+1}`` for Eq. 6), ``[B, n, n]`` bool.

    Returns:
        ``w``, ``[B, n, n]`` in the dtype of ``pos``; ``w[b, i, j]`` is the weight agent ``i``
        gives to neighbour ``j``.
    """
    if pos.ndim != 3 or mask.shape != (*pos.shape[:2], pos.shape[1]):
        raise ValueError(
            f"expected pos [B, n, P] and mask [B, n, n], got pos {tuple(pos.shape)} "
            f"and mask {tuple(mask.shape)}"
        )
    dist = _pairwise_dist(pos)
    dist = dist.to(torch.promote_types(dist.dtype, torch.float32))  # 1/DIST_EPS fits
    d = dist.clamp_min(DIST_EPS).reciprocal().where(mask, 0.0)  # Eq. 3, non-neighbours 0
    total = d.sum(dim=-1, keepdim=True)
    w = d / torch.where(total > 0, total, 1.0)  # Eq. 4; rows without neighbours stay 0
    return w.to(pos.dtype)


def intrinsic_reward(
    next_obs: torch.Tensor,
    predictions: torch.Tensor,
    pos: torch.Tensor,
    next_pos: torch.Tensor,
    *,
    comm_radius: float,
    variant: str = "team",
    error: str = "l2",
) -> torch.Tensor:
    """CoHet intrinsic reward ``r_int^t`` for every agent (Eq. 6, or the CoHet_self variant).

    Args:
        next_obs: ``o_i^{t+1}``, ``[B, n, D]``.
        predictions: ``predictions[b, j, i] = ô_{j,i}^t = f_j(o_i^t, a_i^t)`` (Eq. 5; predictor
            ``j``, target ``i``), ``[B, n, n, D]``.
        pos: ``p_i^t``, ``[B, n, P]``; defines ``N_i^t`` and the weights (Eqs. 3-4).
        next_pos: ``p_i^{t+1}``, ``[B, n, P]``; defines ``N_i^{t+1}``.
        comm_radius: Communication radius of the neighbourhoods, > 0.
        variant: ``"team"`` (Eq. 6, neighbours' predictions) or ``"self"`` (own prediction).
        error: ``"l2"`` (Euclidean norm over ``D``, the paper) or ``"mse"`` (mean squared error
            over ``D``, the reference code).

    Returns:
        ``r_int``, ``[B, n]`` (<= 0). In ``"team"`` an agent with no neighbours gets 0.

    Raises:
        ValueError: On wrong shapes, an unknown ``variant`` or ``error``, or ``comm_radius <= 0``.
    """
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; expected one of {VARIANTS}")
    if error not in ERRORS:
        raise ValueError(f"unknown error {error!r}; expected one of {ERRORS}")
    _check_radius(comm_radius)
    if (
        next_obs.ndim != 3
        or pos.ndim != 3
        or predictions.shape != (*next_obs.shape[:2], *next_obs.shape[1:])
        or pos.shape[:2] != next_obs.shape[:2]
        or next_pos.shape != pos.shape
    ):
        raise ValueError(
            "expected next_obs [B, n, D], predictions [B, n, n, D], pos and next_pos [B, n, P]; "
            f"got next_obs {tuple(next_obs.shape)}, predictions {tuple(predictions.shape)}, "
            f"pos {tuple(pos.shape)}, next_pos {tuple(next_pos.shape)}"
        )

    if variant == "self":
        o_hat = predictions.diagonal(dim1=1, dim2=2).transpose(1, 2)  # [B, n, D]: ô_{i,i}
        r_int = -_error(next_obs - o_hat, error)
        return r_int

    o_hat = predictions.transpose(1, 2)  # [B, i, j, D]: ô_{j,i}
    err = _error(next_obs.unsqueeze(2) - o_hat, error)  # [B, i, j]
    N_i = neighbour_mask(pos, comm_radius) & neighbour_mask(next_pos, comm_radius)
    w = neighbour_weights(pos, N_i).to(err.dtype)  # Eqs. 3-4, distances at time t
    r_int = (-w * err).where(N_i, 0.0).sum(dim=-1)  # Eq. 6; non-neighbours masked out
    return r_int
