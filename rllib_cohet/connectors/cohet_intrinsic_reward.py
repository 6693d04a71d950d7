"""Learner connector: CoHet's intrinsic reward, added to each agent's reward before GAE.

Placed after ``NumpyToTensor`` and before ``GeneralAdvantageEstimation``, so the intrinsic
reward reaches the advantages and value targets (the public reference code adds it after
them, where it never influences training). For every row (sub-env, timestep) it:

1. predicts next observations with the current dynamics models, without gradients
   (Eq. 5; for ``"team"`` only the pairs in N_i^t ∩ N_i^{t+1} that Eq. 6 reads, for
   ``"self"`` each agent's own);
2. computes ``r_int`` with :func:`rllib_cohet.intrinsic.intrinsic_reward` (Eqs. 3-6), using
   the noise-free positions at t and t+1 for the neighbourhoods;
3. adds the intrinsic term to each agent's ``Columns.REWARDS``, except on PPO's artificial
   bootstrap rows (``LOSS_MASK`` 0): ``beta * r_int`` (``beta_mode="plain"``, Algorithm 1:
   r_total = r_ext + beta * r_int) or :func:`rllib_cohet.intrinsic.percent_scaled`
   (``beta_mode="percent"``, the authors' code) over each episode fragment of the batch;
4. writes the dynamics models' own train batch (inputs o_i^t || a_i^t, targets o_i^{t+1}).

Episode fragments (``"percent"``): every episode chunk in ``episodes`` contributes a
contiguous block of rows to each agent's batch, in the order of ``episodes``: its real steps,
then the one bootstrap step ``AddOneTsToEpisodesAndTruncate`` appends (so the episodes'
lengths, read after that connector, already include it). :func:`fragment_ids` turns those
lengths into one id per row and checks them against ``LOSS_MASK`` (the bootstrap rows must
be exactly the last row of each block).

Metrics per agent, means per step over the real (non-bootstrap) rows:
``intrinsic_reward_raw_mean`` (r_int), ``intrinsic_reward_added_mean`` (the term added to
the reward: beta * r_int, or the percent-scaled r_int), ``extrinsic_reward_mean`` (r_ext).
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.utils.annotations import override

from rllib_cohet.envs.actions import actions_for_env
from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.intrinsic import intrinsic_reward, neighbour_mask, percent_scaled
from rllib_cohet.rl_modules.dynamics_module import DYN_INPUT, DYN_TARGET, DYNAMICS_MODULE_ID
from rllib_cohet.settings import IntrinsicSettings


def fragment_ids(episodes: list, agent_id: str, loss_mask: torch.Tensor) -> torch.Tensor:
    """One id per row of ``agent_id``'s train batch: the index of its episode chunk.

    Args:
        episodes: The learner connector's ``MultiAgentEpisode`` chunks, after
            ``AddOneTsToEpisodesAndTruncate`` (each one step longer than it was sampled).
        agent_id: Whose rows.
        loss_mask: That agent's ``Columns.LOSS_MASK``, ``[B]``.

    Returns:
        ``[B]`` int64 on ``loss_mask``'s device, ``0 .. len(episodes) - 1``, non-decreasing.

    Raises:
        RuntimeError: The chunks' lengths do not add up to ``B``, or the bootstrap rows
            (``loss_mask`` False) are not exactly the last row of each chunk.
    """
    lengths = torch.tensor([len(e.agent_episodes[agent_id]) if agent_id in e.agent_episodes
                            else 0 for e in episodes], dtype=torch.long, device=loss_mask.device)
    real = loss_mask.bool()
    if int(lengths.sum()) != real.shape[0]:
        raise RuntimeError(
            f"{agent_id}: the episode chunks have {int(lengths.sum())} steps in all, the "
            f"train batch {real.shape[0]} rows; cannot assign rows to episode fragments"
        )
    lengths = lengths[lengths > 0]
    ids = torch.repeat_interleave(torch.arange(len(lengths), device=real.device), lengths)
    last = torch.zeros_like(real)
    last[lengths.cumsum(0) - 1] = True
    if not torch.equal(~real, last):
        raise RuntimeError(
            f"{agent_id}: bootstrap rows (LOSS_MASK 0) are not the last row of each episode "
            f"chunk; the train batch's row order is not the episodes' order"
        )
    return ids


class CoHetIntrinsicReward(ConnectorV2):
    """Adds the intrinsic term to every agent's rewards and feeds the dynamics models.

    Args:
        settings: CoHet's settings (``beta``, a percentage in ``beta_mode`` "percent";
            ``beta_mode`` "plain" (beta * r_int) or "percent"
            (:func:`~rllib_cohet.intrinsic.percent_scaled` per episode fragment);
            ``variant`` "team" (Eq. 6) or "self"; ``error``; ``comm_radius`` of the
            neighbourhoods in Eqs. 3-6).
        agent_ids: Agent (= module) ids in agent-axis order (the env's).
        layout: The env's observation layout.
        action_low, action_high: Bounds of one agent's action space.
        normalize_actions, clip_actions: RLlib's action post-processing settings, to turn
            the stored (sampled) actions into the actions the env applied.
    """

    def __init__(
        self,
        input_observation_space=None,
        input_action_space=None,
        *,
        settings: IntrinsicSettings,
        agent_ids: list[str],
        layout: ObsLayout,
        action_low,
        action_high,
        normalize_actions: bool,
        clip_actions: bool,
        **kwargs,
    ) -> None:
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.settings, self.agent_ids, self.layout = settings, list(agent_ids), layout
        self.beta = float(settings.beta)
        self.action_low = torch.as_tensor(action_low, dtype=torch.float32)
        self.action_high = torch.as_tensor(action_high, dtype=torch.float32)
        self.normalize_actions, self.clip_actions = normalize_actions, clip_actions

    @override(ConnectorV2)
    def __call__(self, *, rl_module, batch: dict[str, Any], episodes=None, metrics=None,
                 **kwargs) -> Any:
        agents = [batch[aid] for aid in self.agent_ids]
        obs = torch.stack([b[Columns.OBS] for b in agents], dim=1)  # [B, n, S]
        next_obs = torch.stack([b[Columns.NEXT_OBS] for b in agents], dim=1)
        a = torch.stack([b[Columns.ACTIONS] for b in agents], dim=1)  # [B, n, A]
        real = agents[0][Columns.LOSS_MASK].bool()  # [B]: False on bootstrap rows
        layout, s = self.layout, self.settings
        a_env = actions_for_env(a.float(), self.action_low, self.action_high,
                                normalize=self.normalize_actions, clip=self.clip_actions)
        x = torch.cat([layout.scenario_obs(obs), a_env], dim=-1)  # o_i^t || a_i^t
        o_next = layout.scenario_obs(next_obs)  # o_i^{t+1}
        dynamics = rl_module[DYNAMICS_MODULE_ID]
        pos, next_pos = layout.position(obs), layout.position(next_obs)
        with torch.no_grad():
            if s.variant == "team":  # Eq. 5, only for the pairs Eq. 6 reads
                n_i = neighbour_mask(pos, s.comm_radius) & neighbour_mask(
                    next_pos, s.comm_radius)  # [b, i, j]: N_i^t ∩ N_i^{t+1}
                predictions = dynamics.predict_pairs(x, n_i.transpose(1, 2))
            else:  # only the diagonal f_i(o_i, a_i) is read by the "self" variant
                own = dynamics.predict_own(x)
                predictions = torch.diag_embed(own.transpose(1, 2)).permute(0, 2, 3, 1)
            r_int = intrinsic_reward(
                o_next, predictions, pos, next_pos,
                comm_radius=s.comm_radius, variant=s.variant, error=s.error,
            )  # Eqs. 3-6, [B, n]
        r_int = torch.where(real.unsqueeze(-1), r_int, torch.zeros_like(r_int))
        if s.beta_mode == "plain":
            added = [self.beta * r_int[:, k] for k in range(len(agents))]
        else:  # per episode fragment; bootstrap rows are 0 in both inputs
            segment = fragment_ids(episodes, self.agent_ids[0], agents[0][Columns.LOSS_MASK])
            r_ext = torch.stack([b[Columns.REWARDS] for b in agents], dim=1)  # [B, n]
            r_ext_real = torch.where(real.unsqueeze(-1), r_ext, torch.zeros_like(r_ext))
            scaled = percent_scaled(r_int, r_ext_real, segment, self.beta)
            added = [scaled[:, k] for k in range(len(agents))]
        n_real = real.sum().clamp_min(1)
        for k, (aid, b) in enumerate(zip(self.agent_ids, agents, strict=True)):
            r_ext_k = b[Columns.REWARDS]
            if metrics is not None:
                raw = float(r_int[:, k].sum() / n_real)
                term = float(added[k].sum() / n_real)
                metrics.log_value((aid, "extrinsic_reward_mean"),
                                  float((r_ext_k * real).sum() / n_real), window=1)
                for name, value in (("intrinsic_reward_raw_mean", raw),
                                    ("intrinsic_reward_added_mean", term)):
                    metrics.log_value((aid, name), value, window=1)
            b[Columns.REWARDS] = r_ext_k + added[k].to(r_ext_k.dtype)
        batch[DYNAMICS_MODULE_ID] = {DYN_INPUT: x, DYN_TARGET: o_next, Columns.LOSS_MASK: real}
        return batch
