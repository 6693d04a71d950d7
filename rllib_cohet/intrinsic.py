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

How ``r_int`` enters the reward (``beta_mode``, :data:`rllib_cohet.settings.BETA_MODES`):

- ``"plain"``: ``r_total = r_ext + beta * r_int`` (the paper's Algorithm 1; the default).
- ``"percent"``: ``r_total = r_ext + percent_scaled(r_int, r_ext, ...)``
  (:func:`percent_scaled`): per episode fragment and agent, ``r_int`` is rescaled so that
  its largest magnitude is ``beta`` percent of the largest extrinsic reward magnitude. This
  is what the authors' public code does (its "percent" mode, with beta 20); the paper's
  equations do not describe it.
"""

from __future__ import annotations

import math

import torch

from rllib_cohet.nn.comm_graph import neighbour_mask as _comm_neighbour_mask
from rllib_cohet.settings import INTRINSIC_ERRORS, INTRINSIC_VARIANTS

DIST_EPS = 1e-6
"""Lower bound on the distance in Eq. 3 (our choice; the paper and reference code have none)."""

#: The intrinsic rewards' variants ("team", "self"; named with the settings that choose them).
VARIANTS: tuple[str, ...] = tuple(INTRINSIC_VARIANTS.values())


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
    if error not in INTRINSIC_ERRORS:
        raise ValueError(f"unknown error {error!r}; expected one of {INTRINSIC_ERRORS}")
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


def percent_scaled(
    r_int: torch.Tensor, r_ext: torch.Tensor, segment: torch.Tensor, beta: float
) -> torch.Tensor:
    """``r_int`` rescaled to ``beta`` percent of the extrinsic reward scale, per segment and agent.

    For every segment ``s`` (rows ``b`` with ``segment[b] == s``, one episode fragment) and
    agent ``i``, with ``M_ext = max_{b in s} |r_ext[b, i]|`` and
    ``M_int = max_{b in s} |r_int[b, i]|``::

        result[b, i] = r_int[b, i] * (beta / 100) * M_ext / M_int     if M_ext > 0 and M_int > 0
        result[b, i] = 0                                               otherwise

    so ``max_{b in s} |result[b, i]| = (beta / 100) * M_ext``: the intrinsic term is at most
    ``beta`` percent of the largest extrinsic reward of the same agent in the same fragment,
    and its sign and shape over time are r_int's. This is the authors' code's "percent" mode
    (beta 20 in 5 of their 6 scenarios), not an equation of the paper, whose Algorithm 1 adds
    ``beta * r_int`` (``beta_mode="plain"``). Computed as ``(r_int / M_int) * (beta / 100 *
    M_ext)`` so that no intermediate overflows (``|r_int / M_int| <= 1``): the result is
    finite for finite inputs. Rows that must not count (PPO's bootstrap rows) should be 0 in
    both inputs; a zero row never changes a maximum and stays 0.

    Args:
        r_int: Intrinsic rewards, ``[B, n]`` float.
        r_ext: Extrinsic rewards, ``[B, n]`` float.
        segment: ``[B]`` integer; rows with the same value form one segment (any values, in
            any order).
        beta: The percentage, >= 0 and finite.

    Returns:
        ``[B, n]`` in ``r_int``'s dtype.

    Raises:
        ValueError: Shapes that disagree (naming them), a non-integer ``segment``, or a
            negative or non-finite ``beta``.
    """
    if (
        r_int.ndim != 2
        or r_ext.shape != r_int.shape
        or segment.shape != r_int.shape[:1]
    ):
        raise ValueError(
            "percent_scaled expects r_int [B, n], r_ext [B, n] and segment [B]; got r_int "
            f"{tuple(r_int.shape)}, r_ext {tuple(r_ext.shape)}, segment {tuple(segment.shape)}"
        )
    if segment.dtype.is_floating_point or segment.dtype.is_complex or segment.dtype == torch.bool:
        raise ValueError(f"segment must be an integer tensor, got {segment.dtype}")
    if not (beta >= 0 and math.isfinite(beta)):
        raise ValueError(f"beta must be a finite number >= 0, got {beta!r}")
    if r_int.shape[0] == 0:
        return r_int.clone()
    dtype = torch.promote_types(torch.promote_types(r_int.dtype, r_ext.dtype), torch.float32)
    a_int, a_ext = r_int.to(dtype), r_ext.to(dtype)
    _, seg = torch.unique(segment, return_inverse=True)  # dense ids 0 .. S-1
    rows = seg.unsqueeze(-1).expand_as(a_int)  # [B, n]
    zeros = a_int.new_zeros(int(seg.max()) + 1, a_int.shape[1])  # [S, n]
    m_int = zeros.scatter_reduce(0, rows, a_int.abs(), "amax")  # M_int per (segment, agent)
    m_ext = zeros.scatter_reduce(0, rows, a_ext.abs(), "amax")  # M_ext
    ok = (m_int > 0) & (m_ext > 0)
    unit = a_int / torch.where(ok, m_int, 1.0)[seg]  # |unit| <= 1
    scaled = unit * (beta / 100.0 * m_ext)[seg]
    return torch.where(ok[seg], scaled, 0.0).to(r_int.dtype)
