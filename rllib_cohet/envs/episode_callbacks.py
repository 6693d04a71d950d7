"""RLlib's per-episode callbacks, called from the batched runner without a per-step loop.

RLlib's stock ``MultiAgentEnvRunner`` calls ``on_episode_created`` / ``on_episode_start``
after each reset, ``on_episode_step`` after every env step of every sub-env and
``on_episode_end`` when a sub-env's episode ends. :class:`EpisodeCallbacks` gives the batched
:class:`~rllib_cohet.envs.VmasEnvRunner` the same calls with the same keyword arguments
(``episode``, ``env_runner``, ``metrics_logger``, ``env``, ``rl_module``, ``env_index`` and,
at the end, ``prev_episode_chunks``), paying only for the callbacks a user overrides:

* ``on_episode_end`` (the usual custom-metrics hook) costs one call per finished episode and
  nothing per step. Its ``episode`` is the chunk that ``sample()`` returns for training (as in
  RLlib, where the ended episode is the returned chunk), with the steps since the last
  ``sample()`` call; ``prev_episode_chunks`` holds the earlier chunks of that episode.
* ``on_episode_created`` / ``on_episode_start`` build one small episode per reset (its reset
  observation only, as RLlib passes it).
* ``on_episode_step`` is the one that needs a Python loop: when (and only when) it is
  overridden, each sub-env's running episode grows by ``add_env_step`` every step, as in
  RLlib's runner, and the callback sees it after each step.

One ``custom_data`` dict per episode is shared by every object passed for that episode
(start, steps, the chunks and the end), so values stored at the start are there at the end.

Where the calls differ from RLlib's runner (documented, on purpose, for batching):

* ``on_episode_end`` calls come after the ``sample()`` call's last env step (in sub-env, then
  time order), not interleaved with the steps; a sub-env's next ``on_episode_start`` may
  therefore come before the previous episode's ``on_episode_end``.
* The ``env`` argument is the runner's :class:`~rllib_cohet.envs.VmasVectorEnv` (one VMAS env
  of all sub-envs), not a gymnasium vector env of copies.
* Infos are empty dicts (VMAS infos are not recorded on the fast path).
"""

from __future__ import annotations

import importlib
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.callbacks.utils import make_callback
from ray.rllib.env.multi_agent_episode import MultiAgentEpisode

from rllib_cohet.rllib_compat import env_runner_callbacks, set_custom_data
from rllib_cohet.user_folder import put_user_folder_on_path

#: The per-episode callbacks, in the order RLlib calls them.
EPISODE_CALLBACKS = ("on_episode_created", "on_episode_start", "on_episode_step",
                     "on_episode_end")


def import_callbacks(path: str) -> type[RLlibCallback]:
    """The ``RLlibCallback`` subclass named by ``'package.module.ClassName'``.

    The current folder is importable (a ``my_callbacks.py`` next to where ``rllib train``
    runs), as are ``PYTHONPATH`` and installed packages. Ray's workers get the driver's
    ``sys.path``, so they import it too.

    Raises:
        ValueError: The path is not dotted, does not import, or names no RLlibCallback class.
    """
    module_name, _, class_name = path.rpartition(".")
    if not module_name or not class_name:
        raise ValueError(f"runner.callbacks must be 'module.ClassName' (a dotted path to an "
                         f"RLlibCallback subclass), got {path!r}")
    put_user_folder_on_path()
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ValueError(f"runner.callbacks {path!r}: cannot import {module_name!r} ({e}); "
                         f"put it in the current folder or on PYTHONPATH") from None
    cls = getattr(module, class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, RLlibCallback)):
        what = "nothing" if cls is None else type(cls).__name__
        raise ValueError(f"runner.callbacks {path!r}: {module_name}.{class_name} is {what}, "
                         f"not a subclass of ray.rllib.callbacks.callbacks.RLlibCallback")
    return cls


def overridden(runner: Any, name: str) -> bool:
    """Whether a callback class of ``runner`` overrides ``name``, or a function is set for it."""
    if getattr(runner.config, f"callbacks_{name}", None):
        return True
    base = getattr(RLlibCallback, name)
    return any(getattr(type(cb), name, base) is not base for cb in env_runner_callbacks(runner))


class EpisodeCallbacks:
    """The on_episode_* calls of one :class:`~rllib_cohet.envs.VmasEnvRunner`.

    Args:
        runner: The runner (its config, callbacks, metrics, env and module).
    """

    def __init__(self, runner: Any) -> None:
        self.runner = runner
        self.wanted = {name for name in EPISODE_CALLBACKS if overridden(runner, name)}
        self.live_steps = "on_episode_step" in self.wanted
        self.custom: dict[str, dict] = {}  # episode id -> its custom_data
        self.env_index: dict[str, int] = {}  # episode id -> sub-env
        self.live: dict[int, MultiAgentEpisode] = {}  # sub-env -> running episode
        self.chunks: dict[str, list[MultiAgentEpisode]] = defaultdict(list)

    @property
    def active(self) -> bool:
        """Whether any per-episode callback is overridden (else every method is a no-op)."""
        return bool(self.wanted)

    def _call(self, name: str, episode: MultiAgentEpisode, env_index: int, **extra) -> None:
        r = self.runner
        make_callback(
            name,
            callbacks_objects=env_runner_callbacks(r),
            callbacks_functions=getattr(r.config, f"callbacks_{name}", None),
            kwargs=dict(episode=episode, env_runner=r, metrics_logger=r.metrics, env=r.env,
                        rl_module=r.module, env_index=env_index, **extra),
        )

    def _new_episode(self, episode_id: str) -> MultiAgentEpisode:
        batch = self.runner.env.batch
        ids = batch.agent_ids
        episode = MultiAgentEpisode(
            id_=episode_id,
            observation_space=gym.spaces.Dict({a: batch.observation_space for a in ids}),
            action_space=gym.spaces.Dict({a: batch.action_space for a in ids}),
            agent_module_ids={a: a for a in ids},
        )
        set_custom_data(episode, self.custom[episode_id])
        return episode

    def forget_running(self) -> None:
        """Drops the running episodes (a forced reset discards them, as RLlib does)."""
        self.custom.clear()
        self.env_index.clear()
        self.live.clear()
        self.chunks.clear()

    def started(self, envs: Sequence[int], episode_ids: Sequence[str], obs: np.ndarray) -> None:
        """Episodes ``episode_ids`` began in sub-envs ``envs`` with reset ``obs [k, n, S]``."""
        if not self.active:
            return
        ids = self.runner.env.batch.agent_ids
        for e, episode_id, o in zip(envs, episode_ids, obs, strict=True):
            self.custom[episode_id] = {}
            self.env_index[episode_id] = e
            if not self.wanted & {"on_episode_created", "on_episode_start", "on_episode_step"}:
                continue
            episode = self._new_episode(episode_id)
            if "on_episode_created" in self.wanted:
                self._call("on_episode_created", episode, e)
            episode.add_env_reset(observations={a: o[k] for k, a in enumerate(ids)},
                                  infos={a: {} for a in ids})
            if "on_episode_start" in self.wanted:
                self._call("on_episode_start", episode, e)
            if self.live_steps:
                self.live[e] = episode

    def stepped(self, next_obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
                terminated: np.ndarray, truncated: np.ndarray,
                extra: dict[str, np.ndarray]) -> None:
        """One env step of all sub-envs (``[N, n, ...]``; ``next_obs`` before any reset).

        Only with ``on_episode_step`` overridden: a loop over the sub-envs, as RLlib's runner.
        """
        if not self.live_steps:
            return
        ids = self.runner.env.batch.agent_ids
        for e, episode in sorted(self.live.items()):
            term, trunc = bool(terminated[e]), bool(truncated[e])
            episode.add_env_step(
                observations={a: next_obs[e, k] for k, a in enumerate(ids)},
                actions={a: actions[e, k] for k, a in enumerate(ids)},
                rewards={a: float(rewards[e, k]) for k, a in enumerate(ids)},
                infos={a: {} for a in ids},
                terminateds={**{a: term for a in ids}, "__all__": term},
                truncateds={**{a: trunc for a in ids}, "__all__": trunc},
                extra_model_outputs={a: {c: v[e, k] for c, v in extra.items()}
                                     for k, a in enumerate(ids)},
            )
            self._call("on_episode_step", episode, e)
            if term or trunc:
                del self.live[e]

    def sampled(self, episodes: list[MultiAgentEpisode]) -> None:
        """After ``sample()`` built its chunks: shares custom_data, calls on_episode_end."""
        if not self.active:
            return
        for episode in episodes:
            set_custom_data(episode, self.custom.setdefault(episode.id_, {}))
            if not episode.is_done:
                if "on_episode_end" in self.wanted:
                    self.chunks[episode.id_].append(episode)
                continue
            e = self.env_index.pop(episode.id_, -1)
            if "on_episode_end" in self.wanted:
                self._call("on_episode_end", episode, e,
                           prev_episode_chunks=self.chunks.pop(episode.id_, []))
            self.custom.pop(episode.id_, None)
        lookback = self.runner.config.episode_lookback_horizon
        for e, episode in self.live.items():  # continue in the next sample() call, as RLlib
            successor = episode.cut(len_lookback_buffer=lookback)
            set_custom_data(successor, episode.custom_data)
            self.live[e] = successor


__all__ = ["EPISODE_CALLBACKS", "EpisodeCallbacks", "import_callbacks", "overridden"]
