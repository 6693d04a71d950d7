"""RLlib's on_episode_* callbacks on the batched runner, against RLlib's stock runner."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from ray.rllib.callbacks.callbacks import RLlibCallback
from waiting import run

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs.episode_callbacks import import_callbacks

ROOT = Path(__file__).resolve().parent.parent


class Recorder(RLlibCallback):
    """Records what every per-episode call sees; counts steps in the episode's custom_data."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[tuple] = []

    def on_episode_start(self, *, episode, env_index, **kwargs) -> None:
        episode.custom_data["steps"] = 0
        self.calls.append(("start", env_index, len(episode)))

    def on_episode_step(self, *, episode, env_index, **kwargs) -> None:
        episode.custom_data["steps"] += 1
        self.calls.append(("step", env_index, len(episode)))

    def on_episode_end(self, *, episode, env_index, prev_episode_chunks, metrics_logger,
                       **kwargs) -> None:
        team_return = episode.get_return() + sum(c.get_return() for c in prev_episode_chunks)
        self.calls.append(("end", env_index, len(episode), len(prev_episode_chunks),
                           episode.custom_data["steps"], round(float(team_return), 4)))
        self.ended = [*getattr(self, "ended", []), episode]


class EndOnly(RLlibCallback):
    def on_episode_end(self, *, episode, **kwargs) -> None:
        self.ended = [*getattr(self, "ended", []), episode]


def _runner(kind: str, callbacks: type, num_envs: int = 1):
    config = build_ppo_config("navigation", **{"max_steps": 5}, env_runner=kind,
                              num_envs_per_env_runner=num_envs, seed=11, callbacks=callbacks)
    return config.env_runner_cls(config=config)


def _by_kind(calls: list[tuple], kind: str) -> list[tuple]:
    return [c for c in calls if c[0] == kind]


def test_batched_runner_makes_the_stock_runners_episode_calls():
    stock, fast = _runner("stock", Recorder), _runner("batched", Recorder)
    fast.set_state(stock.get_state())  # same weights: deterministic actions, same returns
    # 5-step episodes; 12 + 4 steps: two episodes end in the first call, the third across
    # the two calls (one earlier chunk).
    for runner in (stock, fast):
        runner.sample(num_timesteps=12, explore=False)
        runner.sample(num_timesteps=4, explore=False)
    ref, got = stock._callbacks[0].calls, fast._callbacks[0].calls
    ends = _by_kind(got, "end")
    assert ends == _by_kind(ref, "end")
    assert [e[1:5] for e in ends] == [(0, 5, 0, 5), (0, 5, 0, 5), (0, 3, 1, 5)]
    assert _by_kind(got, "step") == _by_kind(ref, "step")  # lengths 1..5, 1..5, 1, 2, 1..3
    assert len(_by_kind(got, "step")) == 16
    # Both have started the fourth episode (reset right after the third ended).
    assert _by_kind(got, "start") == _by_kind(ref, "start") == [("start", 0, 0)] * 4


def test_on_episode_end_gets_the_returned_chunks_and_costs_no_step_loop():
    runner = _runner("batched", EndOnly, num_envs=3)
    assert runner._episode_callbacks.active and not runner._episode_callbacks.live_steps
    episodes = runner.sample(num_timesteps=3 * 7, explore=True)  # 7 steps per sub-env
    ended = runner._callbacks[0].ended
    assert len(ended) == 3 and all(e.is_done and len(e) == 5 for e in ended)
    assert all(any(e is r for r in episodes) for e in ended)  # the objects sample() returns
    assert not runner._episode_callbacks.live  # no per-step episodes were grown


def test_no_override_no_work():
    runner = _runner("batched", RLlibCallback)
    assert not runner._episode_callbacks.active
    assert len(runner.sample(num_timesteps=7, explore=True)) == 2


@pytest.mark.parametrize("path, message", [
    ("nodots", "must be 'module.ClassName'"),
    ("no_such_module_xyz.Callbacks", "cannot import 'no_such_module_xyz'"),
    ("json.JSONDecoder", "json.JSONDecoder is type, not a subclass of"),
    ("json.Nope", "json.Nope is nothing"),
])
def test_bad_callbacks_paths_are_refused(path, message):
    with pytest.raises(ValueError, match=message):
        import_callbacks(path)


CALLBACKS = '''
from ray.rllib.callbacks.callbacks import RLlibCallback


class MyCallbacks(RLlibCallback):
    def on_episode_start(self, *, episode, **kwargs):
        episode.custom_data["started"] = True

    def on_episode_end(self, *, episode, prev_episode_chunks, metrics_logger, **kwargs):
        team = episode.get_return() + sum(c.get_return() for c in prev_episode_chunks)
        metrics_logger.log_value("my_team_return", team, reduce="mean", window=1000)
        metrics_logger.log_value("my_started_episodes", int(episode.custom_data["started"]),
                                 reduce="sum")
'''


def test_yaml_callbacks_log_a_custom_metric_into_result_json_and_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (tmp_path / "my_module.py").write_text(CALLBACKS)
    storage = tmp_path / "results"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = run(
        [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(ROOT / "configs" /
         "smoke.yaml"), "--stop", '{"training_iteration": 1}', "--storage-path", str(storage),
         "--set", "runner.callbacks=my_module.MyCallbacks", "--num-cpus", "1"],
        cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (trial,) = (storage / "smoke").glob("smoke_*")
    result = json.loads((trial / "result.json").read_text().splitlines()[-1])
    runners = result["env_runners"]
    assert runners["my_started_episodes"] == 4  # 4 sub-envs x one 50-step episode
    assert runners["my_team_return"] == pytest.approx(runners["team_episode_return_mean"],
                                                      abs=1e-4)
    events = EventAccumulator(str(trial)).Reload()
    (scalar,) = events.Scalars("ray/tune/env_runners/my_team_return")
    assert scalar.value == pytest.approx(runners["my_team_return"], abs=1e-4)


def test_a_callbacks_path_that_does_not_import_exits_2(tmp_path):
    proc = run(
        [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(ROOT / "configs" /
         "smoke.yaml"), "--set", "runner.callbacks=not_a_module.MyCallbacks"],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("rllib: error: ") and "runner.callbacks must be a dotted path " \
        "'module.ClassName' of an RLlibCallback subclass in a module on PYTHONPATH" in line
    assert "got 'not_a_module.MyCallbacks'" in line
