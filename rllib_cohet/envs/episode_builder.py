"""Builds RLlib episode chunks in bulk from time-major rollout arrays.

The batched runner records each step as stacked arrays; at the end of ``sample()`` this module
cuts them into one :class:`~ray.rllib.env.multi_agent_episode.MultiAgentEpisode` per sub-env
and episode segment, filling RLlib's buffers with numpy slices directly. The work is per
(sub-env, segment, agent), never per step: RLlib's own ``add_env_step`` path spent most of a
prototype's sampling time building episodes one step at a time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from ray.rllib.env.multi_agent_episode import MultiAgentEpisode
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.env.utils.infinite_lookback_buffer import InfiniteLookbackBuffer

from rllib_cohet.rllib_compat import set_episode_clock


@dataclass
class Rollout:
    """One ``sample()`` call's data, agent-major per sub-env.

    Attributes:
        obs: ``[N, n, T+1, S]`` observation before each step, and after the last one.
        actions: ``[N, n, T, A]`` actions as sampled (stored in the episodes).
        rewards: ``[N, n, T]`` per-agent rewards.
        extra: column -> ``[N, n, T, ...]`` extra model outputs (logp, dist inputs, ...).
        terminated: ``[T, N]`` episode ended by the scenario after step t.
        truncated: ``[T, N]`` episode cut by the time limit after step t.
        final_obs: ``t -> (sub-envs [k] sorted, terminal observations [k, n, S])`` for the
            steps after which an episode ended.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    extra: dict[str, np.ndarray]
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: dict[int, tuple[np.ndarray, np.ndarray]]

    def terminal(self, t: int, e: int) -> np.ndarray:
        """``[n, S]``: the terminal observation of sub-env ``e`` after step ``t``."""
        envs, block = self.final_obs[t]
        return block[np.searchsorted(envs, e)]


def _buf(data) -> InfiniteLookbackBuffer:
    return InfiniteLookbackBuffer(data=data, lookback=0)


def build_episodes(
    rollout: Rollout,
    *,
    agent_ids: list[str],
    episode_ids: list[str],
    new_episode_id: Callable[[int], str],
    env_t: np.ndarray,
    observation_space: gym.Space,
    action_space: gym.Space,
    include_ongoing: bool = True,
) -> list[MultiAgentEpisode]:
    """Cuts ``rollout`` into episode chunks (agent id = module id).

    Args:
        rollout: The recorded data.
        agent_ids: Agent ids in agent-axis order; each agent maps to the module of its name.
        episode_ids: Current episode id per sub-env at the start of the rollout; updated in
            place to the ids of the episodes still running at its end.
        new_episode_id: Sub-env index -> the id of its next episode (called once per
            episode that ends in the rollout, in sub-env then time order).
        env_t: ``[N]`` steps each sub-env's current episode had taken before the rollout;
            updated in place.
        observation_space: One agent's observation space.
        action_space: One agent's action space.
        include_ongoing: Whether to return the chunks of episodes still running.

    Returns:
        Completed episodes and (if ``include_ongoing``) running chunks, in sub-env order.
    """
    T = rollout.actions.shape[2]
    done = rollout.terminated | rollout.truncated
    done_env, done_t = np.nonzero(done.T)  # sorted by env, then time
    ends = np.split(done_t, np.searchsorted(done_env, np.arange(1, done.shape[1])))
    now = time.perf_counter()
    episodes = []
    for e, env_ends in enumerate(ends):
        start = 0
        for t_end in env_ends.tolist():
            episodes.append(
                _episode(rollout, e, start, t_end + 1, rollout.terminal(t_end, e),
                         bool(rollout.terminated[t_end, e]), bool(rollout.truncated[t_end, e]),
                         episode_ids[e], int(env_t[e]), agent_ids, observation_space,
                         action_space, now)
            )
            episode_ids[e], env_t[e], start = new_episode_id(e), 0, t_end + 1
        if start < T and include_ongoing:
            episodes.append(
                _episode(rollout, e, start, T, None, False, False, episode_ids[e],
                         int(env_t[e]), agent_ids, observation_space, action_space, now)
            )
        env_t[e] += T - start
    return episodes


def _episode(
    rollout: Rollout, e: int, start: int, stop: int, final_obs: np.ndarray | None,
    terminated: bool, truncated: bool, episode_id: str, t0: int, agent_ids: list[str],
    observation_space: gym.Space, action_space: gym.Space, now: float,
) -> MultiAgentEpisode:
    """One chunk: steps ``start .. stop-1`` of sub-env ``e``."""
    if final_obs is None:  # running episode: the next observation is recorded in obs
        obs = rollout.obs[e, :, start : stop + 1]
    else:
        obs = np.concatenate([rollout.obs[e, :, start:stop], final_obs[:, None]], axis=1)
    length = stop - start
    ma = MultiAgentEpisode(
        id_=episode_id,
        observation_space=gym.spaces.Dict({aid: observation_space for aid in agent_ids}),
        action_space=gym.spaces.Dict({aid: action_space for aid in agent_ids}),
        agent_module_ids={aid: aid for aid in agent_ids},
        env_t_started=t0,
        len_lookback_buffer=0,
    )
    ma.env_t = t0 + length
    ma.is_terminated, ma.is_truncated = terminated, truncated
    set_episode_clock(ma, now)
    for k, aid in enumerate(agent_ids):
        sa = SingleAgentEpisode(
            id_=f"{episode_id}-{k}",
            observations=_buf(obs[k]),
            actions=_buf(rollout.actions[e, k, start:stop]),
            rewards=_buf(rollout.rewards[e, k, start:stop]),
            infos=_buf([{} for _ in range(length + 1)]),
            extra_model_outputs={
                col: _buf(v[e, k, start:stop]) for col, v in rollout.extra.items()
            },
            terminated=terminated,
            truncated=truncated,
            t_started=t0,
            len_lookback_buffer=0,
            agent_id=aid,
            module_id=aid,
            multi_agent_episode_id=episode_id,
        )
        sa.observation_space, sa.action_space = observation_space, action_space
        set_episode_clock(sa, now)
        ma.agent_episodes[aid] = sa
        ma.agent_t_started[aid] = t0
        ma.env_t_to_agent_t[aid] = _buf(list(range(t0, t0 + length + 1)))
    return ma


__all__ = ["Rollout", "build_episodes"]
