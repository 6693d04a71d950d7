"""Progress lines of long runs: ``i / N`` and the ETA (tqdm's average-rate estimate)."""

from __future__ import annotations

import types

import pytest

from rllib_cohet import progress
from rllib_cohet.progress import RunsProgress, eta_s, format_duration, train_progress
from rllib_cohet.train import IterationLine, TrialsDone


def test_eta_is_elapsed_times_left_over_done():
    assert eta_s(10, 1000, 60.0) == pytest.approx(60.0 * 990 / 10)  # 5940 s
    assert eta_s(1000, 1000, 60.0) == 0.0
    assert eta_s(1200, 1000, 60.0) == 0.0  # past the budget (env steps overshoot)
    assert eta_s(0, 1000, 60.0) is None  # no rate yet
    assert eta_s(5, 1000, 0.0) is None


@pytest.mark.parametrize("seconds, text", [
    (None, "?"), (0.4, "0s"), (9, "9s"), (185, "3m05s"), (3725, "1h02m"), (5940, "1h39m"),
    (2 * 86400 + 3 * 3600 + 59, "2d03h"), (float("inf"), "?")])
def test_durations_read_like_tqdm(seconds, text):
    assert format_duration(seconds) == text


def _result(iteration: int, steps: int, elapsed: float, episodes: int = 0) -> dict:
    return {"training_iteration": iteration, "time_total_s": elapsed, "time_this_iter_s": 6.0,
            "num_env_steps_sampled_lifetime": steps,
            "env_runners": {"num_env_steps_sampled_lifetime": steps,
                            "num_episodes_lifetime": episodes,
                            "team_episode_return_mean": 1.5,
                            "agent_mean_episode_return_mean": 0.375}}


def test_train_progress_takes_every_budget_and_the_earliest_eta():
    p = train_progress({"training_iteration": 1000}, _result(10, 60_000, 60.0))
    assert (p.done, p.totals, p.eta()) == ({"iter": 10}, {"iter": 1000}, "ETA 1h39m")
    # The nested env-step key, and the episode budget that ends first (40 of 50 done).
    p = train_progress({"env_runners/num_env_steps_sampled_lifetime": 600_000,
                        "env_runners/num_episodes_lifetime": 50},
                       _result(10, 60_000, 60.0, episodes=40))
    assert p.of("env_steps") == "/600000" and p.of("episodes") == "/50"
    assert p.eta_s == pytest.approx(15.0)  # 60 s * 10 / 40, not 60 * 540000 / 60000
    # A return target is no budget: no ETA.
    p = train_progress({"env_runners/team_episode_return_mean": 100}, _result(3, 100, 9.0))
    assert (p.totals, p.eta(), p.of("iter")) == ({}, "", "")


def test_iteration_line_shows_i_of_n_and_the_eta(capsys):
    line = IterationLine({"training_iteration": 1000})
    line.on_trial_result(0, [], "sampling_1", _result(10, 60_000, 60.0))
    assert capsys.readouterr().out.strip() == (
        "[sampling_1] iter   10/1000  env_steps     60000  team_return     1.500  "
        "agent_return    0.375     6.0s  ETA 1h39m")
    IterationLine({"num_env_steps_sampled_lifetime": 120_000}).on_trial_result(
        0, [], "t", _result(10, 60_000, 60.0))
    assert "iter   10  env_steps     60000/120000  " in capsys.readouterr().out
    IterationLine({}).on_trial_result(0, [], "t", _result(1, 200, 6.0))
    assert "ETA" not in capsys.readouterr().out  # no stop, no budget


def test_runs_progress_counts_only_this_process_for_the_rate(monkeypatch):
    p = RunsProgress(12, label="runs", done=4)  # resumed: 4 finished before
    assert p.line() == "runs 4/12 done, ETA ?"
    # A fixed clock: on a busy machine, real time between two lines can shift the ETA.
    monkeypatch.setattr(progress, "time", types.SimpleNamespace(monotonic=lambda: 1000.0))
    p.start_s = 900.0  # one run in 100 s, 7 left
    assert p.finished() == "runs 5/12 done, ETA 11m40s"


class _Trial:
    def __init__(self, name: str, status: str) -> None:
        self.name, self.status = name, status

    def __str__(self) -> str:
        return self.name


def test_trials_done_prints_trials_of_total(capsys):
    cb = TrialsDone(4)
    cb.setup()
    trials = [_Trial("a", "TERMINATED"), _Trial("b", "RUNNING"), _Trial("c", "PENDING"),
              _Trial("d", "PENDING")]
    cb.on_trial_start(0, trials, trials[1])  # a resumed search: "a" had finished
    cb.progress.start_s -= 30.0
    cb.on_trial_complete(0, trials, trials[1])
    assert capsys.readouterr().out.strip() == "[b] ended: trials 2/4 done, ETA 1m00s"
    cb.on_trial_error(0, trials, trials[2])
    assert "trials 3/4 done" in capsys.readouterr().out
