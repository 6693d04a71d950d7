"""The batched VMAS EnvRunner: the fast sampling path.

RLlib's stock :class:`MultiAgentEnvRunner` steps ``num_envs_per_env_runner`` env copies in a
Python loop, runs its connector pipelines per step over per-env lists, and grows episode
objects one step at a time. :class:`VmasEnvRunner` instead steps ONE VMAS env holding all
sub-envs, calls the MultiRLModule's ``forward_exploration`` / ``forward_inference`` once per
step for all sub-envs and agents, samples and clips the actions as one tensor, records
stacked arrays and builds the episodes in bulk at the end
(:mod:`rllib_cohet.envs.episode_builder`).

RLlib's episode callbacks (``on_episode_created/start/step/end``) are called through
:class:`~rllib_cohet.envs.episode_callbacks.EpisodeCallbacks`, which costs nothing per step
unless ``on_episode_step`` is overridden (see there for where the calls differ from RLlib's).

What it gives up, on purpose: custom env-to-module / module-to-env connectors (refused at
construction; use the stock runner with :class:`~rllib_cohet.envs.VmasMultiAgentEnv` for
those). Continuation chunks have no lookback buffer (``episode_lookback_horizon`` is not
used).

Metrics: RLlib's standard env-runner metrics (``episode_return_mean`` is the team return,
summed over agents, as in RLlib; ``agent_episode_returns_mean``, ``episode_len_mean``,
``num_env_steps_sampled(_lifetime)``, ...), plus ``team_episode_return_mean`` (sum over
agents) and ``agent_mean_episode_return_mean`` (mean over agents); after a
``sample(num_episodes=M)`` (evaluation) ``episode_returns``, the M episodes' team returns.
"""

from __future__ import annotations

import dataclasses
import math
import time
import uuid
from collections import defaultdict, deque

import numpy as np
import torch
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.callbacks.utils import make_callback
from ray.rllib.core.columns import Columns
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner
from ray.rllib.env.multi_agent_episode import MultiAgentEpisode
from ray.rllib.utils.annotations import override
from ray.rllib.utils.framework import get_device
from ray.rllib.utils.metrics import (
    NUM_AGENT_STEPS_SAMPLED,
    NUM_AGENT_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_SAMPLED,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_EPISODES,
    NUM_EPISODES_LIFETIME,
    NUM_MODULE_STEPS_SAMPLED,
    NUM_MODULE_STEPS_SAMPLED_LIFETIME,
    RLMODULE_INFERENCE_TIMER,
    WEIGHTS_SEQ_NO,
)
from ray.rllib.utils.typing import ResultDict

from rllib_cohet.envs.actions import actions_for_env
from rllib_cohet.envs.episode_builder import Rollout, build_episodes
from rllib_cohet.envs.episode_callbacks import EpisodeCallbacks
from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig
from rllib_cohet.envs.vmas_vector_env import VmasVectorEnv
from rllib_cohet.process_setup import setup_process
from rllib_cohet.rllib_compat import custom_env_connectors

TEAM_EPISODE_RETURN_MEAN = "team_episode_return_mean"
AGENT_MEAN_EPISODE_RETURN_MEAN = "agent_mean_episode_return_mean"
#: Per-episode team returns of a ``sample(num_episodes=...)`` call (evaluation), a list.
EPISODE_RETURNS = "episode_returns"


def runner_device(config: AlgorithmConfig, worker_index: int | None) -> torch.device:
    """The device of an EnvRunner's module.

    A remote runner (``worker_index >= 1``) gets RLlib's choice: a GPU where
    ``num_gpus_per_env_runner > 0``. The local runner lives in the trial's main process,
    which holds a GPU only for the local learner (``num_learners 0`` and
    ``num_gpus_per_learner > 0``); there the module acts on that GPU too (RLlib would keep
    the local runner's module on the CPU).
    """
    if worker_index:
        return get_device(config, config.num_gpus_per_env_runner)
    if config.num_learners == 0 and config.num_gpus_per_learner > 0:
        return get_device(config, config.num_gpus_per_learner)
    return get_device(config, 0)


class VmasEnvRunner(MultiAgentEnvRunner):
    """Samples a batched VMAS env with one joint module forward per step.

    Use it with ``config.env_runners(env_runner_cls=VmasEnvRunner)`` and
    ``config.environment(VmasMultiAgentEnv, env_config={...})``; agent ``agent_k`` must map
    to module ``agent_k`` (one module per agent).
    """

    @override(MultiAgentEnvRunner)
    def __init__(self, config: AlgorithmConfig, **kwargs) -> None:
        setup_process()
        if any(c is not None for c in custom_env_connectors(config)):
            raise ValueError(
                "VmasEnvRunner runs no env-to-module / module-to-env connectors; remove the "
                "custom connector or use RLlib's MultiAgentEnvRunner with VmasMultiAgentEnv."
            )
        super().__init__(config=config, **kwargs)
        if self.module is not None:
            # Acting never trains: eval mode once, so each forward_exploration/inference
            # call does not flip every submodule to eval and back to train.
            self.module.foreach_module(lambda mid, m: m.eval())
        self._done_stats: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._episode_callbacks = EpisodeCallbacks(self)

    # ------------------------------------------------------------------ env

    @override(MultiAgentEnvRunner)
    def make_env(self) -> None:
        if self.env is not None:
            self.env.close()
        vmas_config = VmasConfig.from_dict(dict(self.config.env_config))
        seed = (self._seed if vmas_config.seed is None  # RLlib's seed, offset per worker
                else vmas_config.seed + (self.worker_index or 0))
        vmas_config = dataclasses.replace(vmas_config, seed=seed)
        self.env = VmasVectorEnv(VmasBatch(vmas_config, self.config.num_envs_per_env_runner))
        self.num_envs = self.env.num_envs
        batch = self.env.batch
        self._agent_ids = batch.agent_ids
        low = torch.as_tensor(batch.action_space.low)
        high = torch.as_tensor(batch.action_space.high)
        self._act_low, self._act_high = low, high
        self._needs_initial_reset = True
        make_callback(
            "on_environment_created",
            callbacks_objects=self._callbacks,
            callbacks_functions=self.config.callbacks_on_environment_created,
            kwargs=dict(env_runner=self, metrics_logger=self.metrics, env=self.env,
                        env_context=self.config.env_config),
        )

    @override(MultiAgentEnvRunner)
    def make_module(self) -> None:
        spec = self.config.get_multi_rl_module_spec(
            env=self.env, spaces=self.get_spaces(), inference_only=True
        )
        # RLlib marks only its default module spec inference-only, not per-agent specs
        # given explicitly: without this, EnvRunners would also build the value networks.
        for module_spec in spec.rl_module_specs.values():
            module_spec.inference_only = True
        spec.inference_only = True
        self._device = runner_device(self.config, self.worker_index)
        self.module = spec.build()
        self.module.foreach_module(lambda mid, m: m.to(self._device))

    def _reset_all(self) -> None:
        seed = self.env.batch.config.seed if self._needs_initial_reset else None
        self._obs = self.env.batch.reset(seed=seed)  # on the VMAS device
        n = self.num_envs
        self._episode_ids = [uuid.uuid4().hex for _ in range(n)]
        self._env_t = np.zeros(n, dtype=np.int64)
        # On the VMAS device, made from a tensor there (no factory call needs its name).
        self._ep_return = self._obs.new_zeros((n, len(self._agent_ids)), dtype=torch.float64)
        self._ep_len = np.zeros(n, dtype=np.int64)
        self._ep_start = np.full(n, time.perf_counter())
        self._needs_initial_reset = False
        self._episode_callbacks.forget_running()
        if self._episode_callbacks.active:
            self._episode_callbacks.started(range(n), self._episode_ids,
                                            self._obs.cpu().numpy())

    # ------------------------------------------------------------------ acting

    def act(self, obs: torch.Tensor, explore: bool, random_actions: bool, t: int):
        """``obs [N, n, S]`` -> (actions as sampled ``[N, n, A]``, to env, extra outputs).

        The runner's acting step: one joint module forward, the action distribution sampled
        (``explore``) or its mean, mapped to the env's action bounds. ``rllib render``
        reuses it. ``obs`` may live on any device (VMAS's); the outputs stay on the module's
        device (no host copy here: the rollout goes to the host once per ``sample()``).
        """
        if random_actions:
            u = torch.rand(*obs.shape[:2], self._act_low.shape[0])
            a = self._act_low + u * (self._act_high - self._act_low)
            return a, a, {}
        obs = obs.to(self._device)  # a no-op where VMAS and the module share a device
        batch = {aid: {Columns.OBS: obs[:, k]} for k, aid in enumerate(self._agent_ids)}
        with self.metrics.log_time(RLMODULE_INFERENCE_TIMER):
            if explore:
                out = self.module.forward_exploration(batch, t=t)
            else:
                out = self.module.forward_inference(batch)
        extra = {
            col: torch.stack([out[aid][col] for aid in self._agent_ids], dim=1)
            for col in out[self._agent_ids[0]]
            if isinstance(out[self._agent_ids[0]][col], torch.Tensor)
        }
        a = extra.pop(Columns.ACTIONS, None)
        if a is None:
            module = self.module[self._agent_ids[0]]
            dist_cls = (
                module.get_exploration_action_dist_cls()
                if explore
                else module.get_inference_action_dist_cls()
            )
            dist = dist_cls.from_logits(extra[Columns.ACTION_DIST_INPUTS])
            if not explore:
                dist = dist.to_deterministic()
            a = dist.sample()
            extra.setdefault(Columns.ACTION_LOGP, dist.logp(a))
        a = a.detach()
        return a, self._to_env(a), {k: v.detach() for k, v in extra.items()}

    def _to_env(self, a: torch.Tensor) -> torch.Tensor:
        if self._act_low.device != a.device:  # once: the bounds to the module's device
            self._act_low, self._act_high = self._act_low.to(a.device), self._act_high.to(a.device)
        return actions_for_env(
            a, self._act_low, self._act_high,
            normalize=self.config.normalize_actions, clip=self.config.clip_actions,
        )

    # ------------------------------------------------------------------ sampling

    @override(MultiAgentEnvRunner)
    def _sample(
        self,
        *,
        num_timesteps: int | None = None,
        num_episodes: int | None = None,
        explore: bool,
        random_actions: bool = False,
        force_reset: bool = False,
    ) -> list[MultiAgentEpisode]:
        if force_reset or num_episodes is not None or self._needs_initial_reset:
            self._reset_all()
        N, n = self.num_envs, len(self._agent_ids)
        if num_timesteps is not None:
            per_step = N * n if self.config.count_steps_by == "agent_steps" else N
            num_steps = math.ceil(num_timesteps / per_step)
        runners = self.config.num_env_runners or 1
        t_global = (self.num_env_steps_sampled_lifetime // runners) * runners

        # Every per-step tensor stays on the device it was made on (VMAS's, the module's)
        # and goes to the host once, stacked, after the loop. Host syncs per step: the done
        # mask (and the observation's copy to the module where the two devices differ).
        obs, actions, rewards, terms, truncs = [self._obs], [], [], [], []
        extras: dict[str, list[torch.Tensor]] = defaultdict(list)
        finals: dict[int, tuple[np.ndarray, torch.Tensor]] = {}  # t -> (sub-envs, obs there)
        next_ids: dict[int, deque[str]] = defaultdict(deque)  # episodes begun in the rollout
        callbacks = self._episode_callbacks
        t, done_stats_before = 0, len(self._done_stats)
        if num_episodes is not None:  # episodes ended per sub-env; those each one must end
            ended = np.zeros(N, dtype=np.int64)
            wanted = num_episodes // N + (np.arange(N) < num_episodes % N)
        while (t < num_steps) if num_episodes is None else bool((ended < wanted).any()):
            a, a_env, extra = self.act(obs[-1], explore, random_actions, t_global + t * N)
            next_obs, r, term, trunc = self.env.batch.step(a_env)
            self._ep_return += r
            self._ep_len += 1
            done = term | trunc
            done_host = done.cpu()  # the step's one host sync: which sub-envs finished
            if callbacks.live_steps:  # on_episode_step overridden: a loop over sub-envs
                callbacks.stepped(next_obs.cpu().numpy(), a.cpu().numpy(), r.cpu().numpy(),
                                  term.cpu().numpy(), trunc.cpu().numpy(),
                                  {c: v.cpu().numpy() for c, v in extra.items()})
            if done_host.any():
                idx = done_host.nonzero().flatten()  # host indices (allowed on any device)
                finals[t] = (idx.numpy(), next_obs[idx])  # sub-envs (sorted), [k, n, S]
                self._record_done(idx)
                if num_episodes is not None:
                    ended[idx.numpy()] += 1
                next_obs = self.env.batch.reset_done(done)
                envs = idx.tolist()
                ids = [uuid.uuid4().hex for _ in envs]
                for e, episode_id in zip(envs, ids, strict=True):
                    next_ids[e].append(episode_id)
                if callbacks.active:
                    callbacks.started(envs, ids, next_obs[idx].cpu().numpy())
            actions.append(a)
            rewards.append(r)
            terms.append(term)
            truncs.append(trunc)
            for col, v in extra.items():
                extras[col].append(v)
            obs.append(next_obs)
            t += 1
        self._obs = obs[-1]

        def agent_major(xs: list[torch.Tensor]) -> np.ndarray:  # [T, N, n, ...] -> [N, n, T, ...]
            return np.ascontiguousarray(torch.stack(xs).movedim(0, 2).cpu().numpy())

        extra_np = {col: agent_major(v) for col, v in extras.items()}
        extra_np[WEIGHTS_SEQ_NO] = np.full((N, n, t), self._weights_seq_no)
        rollout = Rollout(
            obs=agent_major(obs),
            actions=agent_major(actions),
            rewards=agent_major(rewards),
            extra=extra_np,
            terminated=torch.stack(terms).cpu().numpy(),
            truncated=torch.stack(truncs).cpu().numpy(),
            final_obs={k: (e, o.cpu().numpy()) for k, (e, o) in finals.items()},
        )
        episodes = build_episodes(
            rollout,
            agent_ids=self._agent_ids,
            episode_ids=self._episode_ids,
            new_episode_id=lambda e: next_ids[e].popleft(),
            env_t=self._env_t,
            observation_space=self.env.batch.observation_space,
            action_space=self.env.batch.action_space,
            include_ongoing=num_episodes is None,
        )
        callbacks.sampled(episodes)
        if num_episodes is not None:
            self._keep_first_episodes(done_stats_before, finals, wanted)
            self._needs_initial_reset = True
        self._log_sampled(N * t, n, rollout)
        return episodes

    def _keep_first_episodes(self, start: int, final_obs: dict, wanted: np.ndarray) -> None:
        """Of the episodes ended since ``_done_stats[start]``: the first ``wanted[e]`` of
        each sub-env ``e`` only, ordered by (round, sub-env); logs their team returns.

        A ``sample(num_episodes=M)`` call (evaluation) runs until every sub-env has ended its
        share of the M episodes (M // N, one more for the first M % N), so the M kept do not
        favour episodes that end early; the metrics then describe exactly those M episodes
        and ``episode_returns`` lists their team returns (RLlib's ``item_series``: the list
        of one evaluation, emptied when reduced).
        """
        envs = np.concatenate([final_obs[t][0] for t in sorted(final_obs)])
        stats = self._done_stats[start:]
        returns, lengths, seconds = (np.concatenate([s[k] for s in stats]) for k in range(3))
        # The k-th episode of its sub-env: its rank among that sub-env's ended episodes.
        order = np.argsort(envs, kind="stable")
        rank = np.empty_like(envs)
        rank[order] = np.arange(len(envs)) - np.searchsorted(envs[order], envs[order])
        keep = np.flatnonzero(rank < wanted[envs])
        keep = keep[np.lexsort((envs[keep], rank[keep]))]
        self._done_stats[start:] = [(returns[keep], lengths[keep], seconds[keep])]
        for team in returns[keep].sum(axis=1).tolist():
            self.metrics.log_value(EPISODE_RETURNS, team, reduce="item_series")

    def _record_done(self, idx: torch.Tensor) -> None:
        """Stores return, length and duration of the episodes that just ended in ``idx``.

        Args:
            idx: The finished sub-envs, a host index tensor.
        """
        now = time.perf_counter()
        i = idx.numpy()
        self._done_stats.append(
            (self._ep_return[idx].cpu().numpy(), self._ep_len[i].copy(), now - self._ep_start[i])
        )
        self._ep_return[idx] = 0.0
        self._ep_len[i] = 0
        self._ep_start[i] = now

    def _log_sampled(self, env_steps: int, n: int, rollout: Rollout) -> None:
        done = rollout.terminated | rollout.truncated
        num_eps = int(done.sum())
        m = self.metrics
        m.log_value(NUM_ENV_STEPS_SAMPLED, env_steps, reduce="sum")
        m.log_value(NUM_ENV_STEPS_SAMPLED_LIFETIME, env_steps, reduce="lifetime_sum",
                    with_throughput=True)
        m.log_value(NUM_EPISODES, num_eps, reduce="sum")
        m.log_value(NUM_EPISODES_LIFETIME, num_eps, reduce="lifetime_sum")
        for aid in self._agent_ids:
            m.log_value((NUM_AGENT_STEPS_SAMPLED, aid), env_steps, reduce="sum")
            m.log_value((NUM_AGENT_STEPS_SAMPLED_LIFETIME, aid), env_steps, reduce="lifetime_sum")
            m.log_value((NUM_MODULE_STEPS_SAMPLED, aid), env_steps, reduce="sum")
            m.log_value((NUM_MODULE_STEPS_SAMPLED_LIFETIME, aid), env_steps,
                        reduce="lifetime_sum")

    # ------------------------------------------------------------------ metrics

    @override(MultiAgentEnvRunner)
    def get_metrics(self) -> ResultDict:
        if self._done_stats:
            returns = np.concatenate([s[0] for s in self._done_stats])
            lengths = np.concatenate([s[1] for s in self._done_stats])
            durations = np.concatenate([s[2] for s in self._done_stats])
            self._done_stats.clear()
            win = max(1, math.ceil(self.config.metrics_num_episodes_for_smoothing
                                   / (self.config.num_env_runners or 1)))
            # Older episodes would fall out of the smoothing window anyway.
            for ret, length, sec in zip(returns[-win:], lengths[-win:], durations[-win:],
                                        strict=True):
                per_agent = dict(zip(self._agent_ids, ret.tolist(), strict=True))
                self._log_episode_metrics(
                    int(length), float(ret.sum()), float(sec), per_agent, dict(per_agent),
                    {aid: int(length) for aid in self._agent_ids},
                )
                self.metrics.log_value(TEAM_EPISODE_RETURN_MEAN, float(ret.sum()), window=win)
                self.metrics.log_value(AGENT_MEAN_EPISODE_RETURN_MEAN, float(ret.mean()),
                                       window=win)
        return self.metrics.reduce()


__all__ = ["AGENT_MEAN_EPISODE_RETURN_MEAN", "EPISODE_RETURNS", "TEAM_EPISODE_RETURN_MEAN",
           "VmasEnvRunner"]
