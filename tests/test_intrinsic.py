"""CoHet intrinsic reward (Eqs. 3-6) against values worked out by hand."""

from __future__ import annotations

import re

import pytest
import torch

from rllib_cohet.intrinsic import (
    DIST_EPS,
    intrinsic_reward,
    neighbour_mask,
    neighbour_weights,
    percent_scaled,
)

# Three agents on a line. At t:   agent 0 at x=0, agent 1 at x=1, agent 2 at x=-2,
#   distances d01 = 1, d02 = 2, d12 = 3 (all within radius 3.5).
# At t+1: agent 2 moves to x=-2.6: d01 = 1, d02 = 2.6, d12 = 3.6 > 3.5, so the pair (1, 2) is
#   in range at t only and is excluded. N_0 = {1, 2}, N_1 = {0}, N_2 = {0}.
# Weights at t for agent 0: d = 1/1 and 1/2 -> w_1 = 1 / 1.5 = 2/3, w_2 = 0.5 / 1.5 = 1/3.
RADIUS = 3.5
POS = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [-2.0, 0.0]]])
NEXT_POS = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [-2.6, 0.0]]])

# Error of predictor j for target i, E[j][i]: predictions[0, j, i] = next_obs[0, i] + (E[j][i], 0).
E = [
    [0.5, 1.0, 4.0],
    [3.0, 0.25, 5.0],
    [6.0, 8.0, 0.75],
]
NEXT_OBS = torch.tensor([[[1.0, -1.0], [2.0, 0.5], [0.0, 3.0]]])


def _predictions(next_obs: torch.Tensor, e: list[list[float]]) -> torch.Tensor:
    """predictions[0, j, i] = next_obs[0, i] + (e[j][i], 0, ..., 0)."""
    offset = torch.zeros(1, len(e), len(e), next_obs.shape[-1])
    offset[0, :, :, 0] = torch.tensor(e)
    return next_obs.unsqueeze(1) + offset


PRED = _predictions(NEXT_OBS, E)


def test_team_l2_excludes_pair_out_of_range_at_t_plus_1() -> None:
    r = intrinsic_reward(NEXT_OBS, PRED, POS, NEXT_POS, comm_radius=RADIUS)
    assert r.shape == (1, 3)
    # r_0 = -(2/3 * E[1][0] + 1/3 * E[2][0]) = -(2/3 * 3 + 1/3 * 6) = -4
    # r_1 = -E[0][1] = -1   (with agent 2 wrongly included: -(3/4 * 1 + 1/4 * 8) = -2.75)
    # r_2 = -E[0][2] = -4   (with agent 1 wrongly included: -(3/5 * 4 + 2/5 * 5) = -4.4)
    assert r[0].tolist() == pytest.approx([-4.0, -1.0, -4.0])


def test_mask_and_weights_by_hand() -> None:
    mask_t = neighbour_mask(POS, RADIUS)
    mask = mask_t & neighbour_mask(NEXT_POS, RADIUS)
    assert mask_t[0].tolist() == [[False, True, True], [True, False, True], [True, True, False]]
    assert mask[0].tolist() == [[False, True, True], [True, False, False], [True, False, False]]
    w = neighbour_weights(POS, mask)
    assert w[0].tolist() == [
        pytest.approx([0.0, 2 / 3, 1 / 3]),
        pytest.approx([1.0, 0.0, 0.0]),
        pytest.approx([1.0, 0.0, 0.0]),
    ]


def test_radius_is_inclusive() -> None:
    # d01 = 1 exactly equals the radius: neighbours (the paper's "within comm_radius").
    pos = torch.tensor([[[0.0, 0.0], [1.0, 0.0]]])
    assert neighbour_mask(pos, 1.0)[0].tolist() == [[False, True], [True, False]]
    assert neighbour_mask(pos, 0.999)[0].tolist() == [[False, False], [False, False]]


def test_weights_use_distances_at_t_not_t_plus_1() -> None:
    # At t agent 1 is at distance 1 and agent 2 at distance 2 from agent 0 (w = 2/3, 1/3);
    # at t+1 they swap (t+1 distances would give w = 1/3, 2/3). Only agent 1's prediction for
    # agent 0 is wrong, by 3: time-t weights give r_0 = -2/3 * 3 = -2, t+1 weights would give -1.
    pos = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]]])
    next_pos = torch.tensor([[[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]])
    next_obs = torch.zeros(1, 3, 2)
    e = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    r = intrinsic_reward(next_obs, _predictions(next_obs, e), pos, next_pos, comm_radius=10.0)
    assert r[0, 0].item() == pytest.approx(-2.0)


def test_self_variant() -> None:
    # r_i = -E[i][i], whatever the neighbourhoods.
    r = intrinsic_reward(NEXT_OBS, PRED, POS, NEXT_POS, comm_radius=RADIUS, variant="self")
    assert r[0].tolist() == pytest.approx([-0.5, -0.25, -0.75])
    far = torch.tensor([[[0.0, 0.0], [100.0, 0.0], [-100.0, 0.0]]])
    r_far = intrinsic_reward(NEXT_OBS, PRED, far, far, comm_radius=RADIUS, variant="self")
    assert r_far[0].tolist() == pytest.approx([-0.5, -0.25, -0.75])


def test_l2_versus_mse() -> None:
    # Two neighbours, D = 2. Agent 1 predicts agent 0 off by (3, 4): l2 = 5, mse = 25/2 = 12.5.
    # Agent 0 predicts agent 1 off by (6, -8): l2 = 10, mse = 100/2 = 50.
    # Own predictions: agent 0 off by (1, 1): l2 = sqrt(2), mse = 1; agent 1 off by (0, 2):
    # l2 = 2, mse = 2.
    pos = torch.tensor([[[0.0, 0.0], [1.0, 1.0]]])
    next_obs = torch.tensor([[[1.0, 1.0], [0.0, 0.0]]])
    pred = torch.tensor([[[[2.0, 2.0], [6.0, -8.0]], [[4.0, 5.0], [0.0, 2.0]]]])  # [1, j, i, D]
    kw = {"comm_radius": 2.0}
    r_l2 = intrinsic_reward(next_obs, pred, pos, pos, **kw)
    assert r_l2[0].tolist() == pytest.approx([-5.0, -10.0])
    r_mse = intrinsic_reward(next_obs, pred, pos, pos, error="mse", **kw)
    assert r_mse[0].tolist() == pytest.approx([-12.5, -50.0])
    r_self = intrinsic_reward(next_obs, pred, pos, pos, variant="self", **kw)
    assert r_self[0].tolist() == pytest.approx([-(2**0.5), -2.0])
    r_self_mse = intrinsic_reward(next_obs, pred, pos, pos, variant="self", error="mse", **kw)
    assert r_self_mse[0].tolist() == pytest.approx([-1.0, -2.0])


def test_team_mse_three_agents() -> None:
    # mse of an offset (e, 0) is e^2 / 2: r_0 = -(2/3 * 9/2 + 1/3 * 36/2) = -9,
    # r_1 = -1/2, r_2 = -16/2 = -8.
    r = intrinsic_reward(NEXT_OBS, PRED, POS, NEXT_POS, comm_radius=RADIUS, error="mse")
    assert r[0].tolist() == pytest.approx([-9.0, -0.5, -8.0])


def test_no_neighbours_gives_exactly_zero_and_ignores_their_predictions() -> None:
    far = torch.tensor([[[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]])
    pred = PRED.clone()
    pred[0, 0, 1] = float("nan")  # a non-neighbour's prediction is never read
    r = intrinsic_reward(NEXT_OBS, pred, far, far, comm_radius=RADIUS)
    assert r[0].tolist() == [0.0, 0.0, 0.0]
    assert not torch.signbit(r).any()


def test_single_agent() -> None:
    next_obs = torch.tensor([[[1.0, 2.0]], [[0.0, 0.0]]])  # B = 2, n = 1
    pred = torch.tensor([[[[4.0, 6.0]]], [[[0.0, 1.0]]]])  # off by (3, 4) and (0, 1)
    pos = torch.zeros(2, 1, 2)
    r_team = intrinsic_reward(next_obs, pred, pos, pos, comm_radius=1.0)
    assert r_team.shape == (2, 1)
    assert r_team.tolist() == [[0.0], [0.0]]
    r_self = intrinsic_reward(next_obs, pred, pos, pos, comm_radius=1.0, variant="self")
    assert r_self[:, 0].tolist() == pytest.approx([-5.0, -1.0])


def test_two_coincident_neighbours_split_evenly() -> None:
    # All three agents at the same point: every distance is clamped to DIST_EPS, so each agent
    # weighs its two neighbours 1/2 each. r_0 = -(E[1][0] + E[2][0]) / 2 = -(3 + 6) / 2 = -4.5,
    # r_1 = -(1 + 8) / 2 = -4.5, r_2 = -(4 + 5) / 2 = -4.5.
    pos = torch.zeros(1, 3, 2)
    w = neighbour_weights(pos, neighbour_mask(pos, RADIUS))
    assert w[0].tolist() == [
        pytest.approx([0.0, 0.5, 0.5]),
        pytest.approx([0.5, 0.0, 0.5]),
        pytest.approx([0.5, 0.5, 0.0]),
    ]
    r = intrinsic_reward(NEXT_OBS, PRED, pos, pos, comm_radius=RADIUS)
    assert torch.isfinite(r).all()
    assert r[0].tolist() == pytest.approx([-4.5, -4.5, -4.5])


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16, torch.float32, torch.float64])
def test_coincident_neighbour_takes_almost_all_weight(dtype: torch.dtype) -> None:
    # Agent 1 sits on agent 0, agent 2 is at distance 1. d = 1/DIST_EPS = 1e6 and 1:
    # w_1 = 1e6 / (1e6 + 1), w_2 = 1 / (1e6 + 1). Finite in every float dtype.
    assert DIST_EPS == 1e-6
    pos = torch.tensor([[[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]], dtype=dtype)
    w = neighbour_weights(pos, neighbour_mask(pos, RADIUS))
    assert w.dtype == dtype
    assert torch.isfinite(w).all()
    tol = {torch.float16: 1e-2, torch.bfloat16: 1e-2, torch.float32: 1e-6}.get(dtype, 1e-12)
    assert w[0, 0].tolist() == pytest.approx([0.0, 1e6 / (1e6 + 1), 1 / (1e6 + 1)], abs=tol)
    assert w[0].sum(dim=-1).tolist() == pytest.approx([1.0, 1.0, 1.0], abs=tol)
    r = intrinsic_reward(NEXT_OBS.to(dtype), PRED.to(dtype), pos, pos, comm_radius=RADIUS)
    assert r.dtype == dtype
    assert torch.isfinite(r).all()
    # r_0 ~ -E[1][0] = -3 (agent 2's error 6 gets weight 1e-6).
    assert r[0, 0].item() == pytest.approx(-(3 * 1e6 + 6) / (1e6 + 1), abs=tol * 10)


def test_batch_rows_are_independent() -> None:
    # Row 0: the three-agent example. Row 1: same observations and predictions, agents far
    # apart (team reward 0). Row 2: row 0's positions with every pair in range at t+1 too, so
    # agent 1 weighs agents 0, 2 by 1/1, 1/3 -> 3/4, 1/4: r_1 = -(3/4 * 1 + 1/4 * 8) = -2.75;
    # agent 2 weighs 0, 1 by 1/2, 1/3 -> 3/5, 2/5: r_2 = -(3/5 * 4 + 2/5 * 5) = -4.4.
    far = torch.tensor([[[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]])
    pos = torch.cat([POS, far, POS])
    next_pos = torch.cat([NEXT_POS, far, POS])
    next_obs = NEXT_OBS.expand(3, -1, -1)
    pred = PRED.expand(3, -1, -1, -1)
    r = intrinsic_reward(next_obs, pred, pos, next_pos, comm_radius=RADIUS)
    assert r.shape == (3, 3)
    assert r[0].tolist() == pytest.approx([-4.0, -1.0, -4.0])
    assert r[1].tolist() == [0.0, 0.0, 0.0]
    assert r[2].tolist() == pytest.approx([-4.0, -2.75, -4.4])


_GOOD = {
    "next_obs": (1, 3, 2),
    "predictions": (1, 3, 3, 2),
    "pos": (1, 3, 2),
    "next_pos": (1, 3, 2),
}


@pytest.mark.parametrize(
    ("name", "shape"),
    [
        ("next_obs", (3, 2)),  # wrong ndim
        ("next_obs", (1, 3, 4)),  # D mismatch with predictions
        ("predictions", (1, 3, 2)),  # [B, n, D] instead of [B, n, n, D]
        ("predictions", (1, 3, 2, 2)),  # not n x n
        ("predictions", (2, 3, 3, 2)),  # B mismatch
        ("pos", (1, 2, 2)),  # n mismatch
        ("pos", (3, 2)),  # wrong ndim
        ("next_pos", (1, 3, 3)),  # P mismatch
    ],
)
def test_wrong_shapes_raise_with_shapes_in_message(name: str, shape: tuple[int, ...]) -> None:
    tensors = {k: torch.zeros(s) for k, s in _GOOD.items()}
    tensors[name] = torch.zeros(shape)
    with pytest.raises(ValueError, match=re.escape(f"{name} {shape}")):
        intrinsic_reward(**tensors, comm_radius=1.0)


def test_helpers_reject_wrong_shapes() -> None:
    with pytest.raises(ValueError, match=re.escape("(3, 2)")):
        neighbour_mask(torch.zeros(3, 2), 1.0)
    with pytest.raises(ValueError, match=re.escape("mask (1, 3, 4)")):
        neighbour_weights(torch.zeros(1, 3, 2), torch.zeros(1, 3, 4, dtype=torch.bool))


def test_unknown_variant_or_error_names_the_value_and_options() -> None:
    args = (NEXT_OBS, PRED, POS, NEXT_POS)
    with pytest.raises(ValueError, match=r"'tem'.*'team', 'self'"):
        intrinsic_reward(*args, comm_radius=RADIUS, variant="tem")
    with pytest.raises(ValueError, match=r"'l1'.*'l2', 'mse'"):
        intrinsic_reward(*args, comm_radius=RADIUS, error="l1")


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan")])
def test_non_positive_radius_raises(radius: float) -> None:
    with pytest.raises(ValueError, match="comm_radius"):
        intrinsic_reward(NEXT_OBS, PRED, POS, NEXT_POS, comm_radius=radius)
    with pytest.raises(ValueError, match="comm_radius"):
        intrinsic_reward(NEXT_OBS, PRED, POS, NEXT_POS, comm_radius=radius, variant="self")
    with pytest.raises(ValueError, match="comm_radius"):
        neighbour_mask(POS, radius)


# ---------------------------------------------------------------- percent mode
# Two segments (ids 7 and 3, rows interleaved to show order does not matter), two agents.
# Segment 7 = rows 0, 2; segment 3 = rows 1, 3, 4.
#   agent 0, seg 7: M_int = 3, M_ext = 5 (a negative r_ext) -> factor 0.2 * 5 / 3 = 1/3.
#   agent 0, seg 3: M_int = 2, M_ext = 0.2 -> factor 0.2 * 0.2 / 2 = 0.02.
#   agent 1, seg 7: r_ext all 0 -> result 0.
#   agent 1, seg 3: r_int all 0 -> result 0 (no 0/0).
PCT_SEGMENT = torch.tensor([7, 3, 7, 3, 3])
PCT_R_INT = torch.tensor([[-1.0, -2.0], [-0.5, 0.0], [-3.0, -1.0], [-2.0, 0.0], [0.0, 0.0]])
PCT_R_EXT = torch.tensor([[1.0, 0.0], [0.1, 1.0], [-5.0, 0.0], [0.2, -3.0], [-0.05, 2.0]])
PCT_EXPECTED = torch.tensor(
    [[-1.0 / 3, 0.0], [-0.01, 0.0], [-1.0, 0.0], [-0.04, 0.0], [0.0, 0.0]])


def test_percent_scaled_per_segment_and_agent_by_hand() -> None:
    out = percent_scaled(PCT_R_INT, PCT_R_EXT, PCT_SEGMENT, beta=20.0)
    assert out.shape == (5, 2) and out.dtype == torch.float32
    torch.testing.assert_close(out, PCT_EXPECTED, rtol=1e-6, atol=0.0)
    # the defining property: max |result| = beta / 100 * max |r_ext| where r_int is nonzero
    assert out[[0, 2], 0].abs().max() == pytest.approx(0.2 * 5.0, rel=1e-7)
    assert out[[1, 3, 4], 0].abs().max() == pytest.approx(0.2 * 0.2, rel=1e-7)


def test_percent_scaled_beta_zero_and_scaling_in_beta() -> None:
    assert torch.equal(percent_scaled(PCT_R_INT, PCT_R_EXT, PCT_SEGMENT, 0.0),
                       torch.zeros(5, 2))
    torch.testing.assert_close(percent_scaled(PCT_R_INT, PCT_R_EXT, PCT_SEGMENT, 100.0),
                               5 * PCT_EXPECTED, rtol=1e-6, atol=0.0)


def test_percent_scaled_one_segment_keeps_sign_and_shape_of_r_int() -> None:
    r_int = torch.tensor([[-4.0], [2.0], [-1.0]])
    r_ext = torch.tensor([[-10.0], [0.0], [3.0]])  # M_ext = 10 -> factor 0.5 * 10 / 4 = 1.25
    out = percent_scaled(r_int, r_ext, torch.zeros(3, dtype=torch.long), beta=50.0)
    torch.testing.assert_close(out, torch.tensor([[-5.0], [2.5], [-1.25]]))


def test_percent_scaled_is_finite_for_tiny_r_int_and_empty_batches() -> None:
    r_int = torch.tensor([[-1e-45, 0.0]])  # a subnormal: M_ext / M_int would overflow
    r_ext = torch.tensor([[3.0e38, 1.0]])
    out = percent_scaled(r_int, r_ext, torch.zeros(1, dtype=torch.long), beta=20.0)
    assert torch.isfinite(out).all() and out[0, 0] == pytest.approx(-0.2 * 3.0e38, rel=1e-6)
    empty = percent_scaled(torch.zeros(0, 3), torch.zeros(0, 3), torch.zeros(0, dtype=torch.long),
                           20.0)
    assert empty.shape == (0, 3)


@pytest.mark.parametrize(("r_int", "r_ext", "segment", "message"), [
    ((4, 2), (4, 3), (4,), "r_int (4, 2), r_ext (4, 3), segment (4,)"),
    ((4, 2), (4, 2), (3,), "r_int (4, 2), r_ext (4, 2), segment (3,)"),
    ((4,), (4,), (4,), "r_int (4,), r_ext (4,), segment (4,)"),
])
def test_percent_scaled_shape_mismatch_names_the_shapes(r_int, r_ext, segment, message) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        percent_scaled(torch.zeros(r_int), torch.zeros(r_ext),
                       torch.zeros(segment, dtype=torch.long), 20.0)


def test_percent_scaled_rejects_bad_beta_and_float_segments() -> None:
    args = (PCT_R_INT, PCT_R_EXT)
    for beta in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="beta must be a finite number >= 0"):
            percent_scaled(*args, PCT_SEGMENT, beta)
    with pytest.raises(ValueError, match="segment must be an integer tensor"):
        percent_scaled(*args, PCT_SEGMENT.float(), 20.0)
