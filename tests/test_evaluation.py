"""Held-out evaluation: RLlib's evaluation EnvRunner on the batched runner, marl-eval JSON,
the absolute metric and ``rllib report`` on it; a real smoke run through ``rllib train``."""

from __future__ import annotations

import csv
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_errors import run_bad
from waiting import run

# Imported outside any capsys capture (see tests/test_cli.py).
import rllib_cohet.config  # noqa: F401
import rllib_cohet.ray_start  # noqa: F401
from rllib_cohet import cli
from rllib_cohet.evaluation.marl_eval_layout import read_marl_eval
from rllib_cohet.settings import EVALUATION_SEED_OFFSET

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "RAY_DEDUP_LOGS": "0"}
#: Evaluation episodes per interval (the smoke run trains on 4 sub-envs) and absolute ones.
EPISODES, ABSOLUTE = 3, 5
EVALUATION = [f"evaluation.{k}={v}" for k, v in (
    ("interval", 1), ("episodes", EPISODES), ("absolute_episodes", ABSOLUTE),
    ("write_json", "true"))]


@pytest.fixture(scope="module")
def trial(tmp_path_factory) -> Path:
    """``rllib train`` of configs/smoke.yaml, 2 iterations, evaluation every iteration,
    a checkpoint every iteration, marl_eval.json written at the end."""
    storage = tmp_path_factory.mktemp("results")
    proc = run(
        [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(SMOKE),
         "--stop", '{"training_iteration": 2}', "--checkpoint-freq", "1",
         "--storage-path", str(storage), "--num-cpus", "2",
         *[a for kv in EVALUATION for a in ("--set", kv)]],
        cwd=ROOT, env=ENV,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (path,) = (storage / "smoke").glob("smoke_*")
    assert f"wrote {path / 'marl_eval.json'}" in proc.stdout
    return path


def _results(trial: Path) -> list[dict]:
    return [json.loads(line) for line in (trial / "result.json").read_text().splitlines()]


def test_evaluation_keys_in_result_json_progress_csv_and_tensorboard(trial):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    for row in _results(trial):
        ev = row["evaluation"]["env_runners"]
        returns = ev["episode_returns"]
        assert len(returns) == EPISODES  # one evaluation's episodes, not a running window
        assert ev["episode_return_mean"] == pytest.approx(np.mean(returns))
        assert ev["episode_len_mean"] == 50  # whole episodes (max_steps 50)
    with open(trial / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and all(r["evaluation/env_runners/episode_return_mean"] for r in rows)
    tags = EventAccumulator(str(trial)).Reload().Tags()
    assert "ray/tune/evaluation/env_runners/episode_return_mean" in tags["scalars"]
    assert "ray/tune/evaluation/env_runners/episode_returns" in tags["histograms"]
    # Seconds per evaluation: RLlib's timer (reported from the second result on).
    assert _results(trial)[-1]["timers"]["evaluation_iteration"] > 0


def test_evaluation_envs_are_seeded_apart_from_training(trial):
    params = json.loads((trial / "params.json").read_text())
    training_seeds = {params["seed"] + k for k in range(params["num_env_runners"] + 1)}
    eval_config = params["evaluation_config"]
    assert eval_config["env_config"]["seed"] == params["seed"] + EVALUATION_SEED_OFFSET
    assert eval_config["env_config"]["seed"] not in training_seeds
    assert eval_config["explore"] is False  # deterministic actions
    assert eval_config["num_envs_per_env_runner"] == EPISODES  # one batched rollout
    assert params["evaluation_num_env_runners"] == 0


def test_train_writes_marl_eval_json_with_the_configured_lengths(trial):
    (run_,) = read_marl_eval(trial / "marl_eval.json")
    assert (run_.env, run_.task, run_.algorithm, run_.seed) == (
        "vmas", "navigation", "cohet_team", "seed_0")
    assert [s.step_count for s in run_.steps] == [200, 400]  # env steps at each evaluation
    rows = _results(trial)
    for step, row in zip(run_.steps, rows, strict=True):
        assert list(step.metrics["return"]) == pytest.approx(
            row["evaluation"]["env_runners"]["episode_returns"])
    assert len(run_.absolute["return"]) == ABSOLUTE
    (final,) = read_marl_eval(trial / "marl_eval_final.json")
    assert len(final.absolute["return"]) == ABSOLUTE


def test_rllib_evaluate_out_repeats_the_absolute_metric(trial, ray_session, tmp_path, capsys):
    """Deterministic actions on the same evaluation seed: the same per-episode values."""
    out = tmp_path / "results.json"
    assert cli.main(["evaluate", str(trial.parent), "--out", str(out), "--name", "team"]) == 0
    printed = capsys.readouterr().out
    assert "vmas/navigation/team/seed_0: 2 evaluation(s); absolute metric (best," in printed
    (again,) = read_marl_eval(out)
    (before,) = read_marl_eval(trial / "marl_eval.json")
    assert again.algorithm == "team"
    assert list(again.absolute["return"]) == pytest.approx(list(before.absolute["return"]))
    # The best checkpoint by evaluation return is the one whose evaluation mean is highest.
    means = [np.mean(s.metrics["return"]) for s in before.steps]
    best = f"checkpoint_00000{int(np.argmax(means))}"
    assert f"(best, {best})" in printed


def test_rllib_report_on_the_json(trial, tmp_path, capsys):
    out = tmp_path / "report"
    assert cli.main(["report", str(trial / "marl_eval.json"), "--out", str(out),
                     "--reps", "50"]) == 0
    for name in ("aggregates.png", "performance_profile.png", "sample_efficiency.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    rows = list(csv.DictReader((out / "report.csv").open()))
    assert {r["algorithm"] for r in rows} == {"cohet_team"}
    assert "| cohet_team | 1 |" in (out / "report.md").read_text()


def test_the_batched_runner_keeps_each_sub_envs_first_episodes():
    """M episodes on N sub-envs: the first M // N (+1) of each, ordered by round then sub-env,
    whatever ends first; the same seed and deterministic actions repeat them."""
    from rllib_cohet.config import build_ppo_config
    from rllib_cohet.envs.vmas_env_runner import EPISODE_RETURNS, VmasEnvRunner

    config = build_ppo_config("navigation", "hetgppo", max_steps=20, seed=3,
                              num_envs_per_env_runner=3, train_batch_size_per_learner=60,
                              model_config={"hidden": [8], "z_dim": 4, "h_dim": 4})
    runner = VmasEnvRunner(config=config)
    try:
        def returns(m: int) -> list[float]:
            episodes = runner.sample(num_episodes=m, explore=False)
            values = list(runner.metrics.peek(EPISODE_RETURNS))
            runner.get_metrics()
            team = [float(e.get_return()) for e in episodes]  # every episode that ended
            assert all(min(abs(v - t) for t in team) < 1e-4 for v in values)
            return values

        three, five = returns(3), returns(5)
        assert len(three) == 3 and len(five) == 5
        assert five[:3] == pytest.approx(three)  # round 0 of sub-envs 0, 1, 2: the same
        assert len(set(np.round(three, 6))) == 3  # the sub-envs start apart
    finally:
        runner.stop()


@pytest.mark.parametrize(("overrides", "expected"), [
    (["evaluation.episodes=-1"], "evaluation.episodes must be an integer >= 1, got -1"),
    (["evaluation.interval=-2"], "evaluation.interval must be an integer >= 0, got -2"),
    (["evaluation.write_json=true"], "evaluation.interval must be an integer >= 1 when "
                                     "evaluation.write_json is true (0 is off), got 0"),
    (["evaluation.interval=1", "evaluation.absolute_episodes=0"],
     "evaluation.absolute_episodes must be an integer >= 1 or null, got 0"),
])
def test_bad_evaluation_settings_exit_2(overrides, expected, tmp_path, capsys, monkeypatch):
    args = ["train", "-f", str(SMOKE), "--storage-path", str(tmp_path),
            *[a for kv in overrides for a in ("--set", kv)]]
    assert expected in run_bad(args, capsys, monkeypatch)
    assert not list(tmp_path.iterdir())


def test_evaluate_out_bad_input_exit_2(tmp_path, capsys, monkeypatch):
    assert "--out x.txt: the results file must end in .json" in run_bad(
        ["evaluate", str(tmp_path), "--out", "x.txt"], capsys, monkeypatch)
    assert "folder nope does not exist" in run_bad(
        ["evaluate", str(tmp_path), "--out", "nope/r.json"], capsys, monkeypatch)
    # A trial trained without evaluation.
    plain = tmp_path / "exp" / "plain_0"
    plain.mkdir(parents=True)
    (plain / "result.json").write_text(json.dumps({"training_iteration": 1}) + "\n")
    (plain / "params.json").write_text(json.dumps(
        {"seed": 0, "env_config": {"scenario": "navigation"},
         "learner_config_dict": {"rllib_cohet": {"variant": "hetgppo"}}}))
    out = tmp_path / "r.json"
    assert "has no evaluation results" in run_bad(
        ["evaluate", str(tmp_path / "exp"), "--out", str(out)], capsys, monkeypatch)
    assert "--name given 2 time(s) for 1 run path(s)" in run_bad(
        ["evaluate", str(plain), "--out", str(out), "--name", "a", "--name", "b"],
        capsys, monkeypatch)
    assert not out.exists()




def test_evaluation_off_builds_no_evaluation_runner():
    from ray.rllib.algorithms.algorithm import Algorithm

    from rllib_cohet.config import build_ppo_config

    off = build_ppo_config("navigation", "hetgppo")
    assert off.evaluation_interval is None  # RLlib's default: nothing evaluated
    assert not Algorithm._should_create_evaluation_env_runners(off)
    on = build_ppo_config("navigation", "hetgppo", interval=5, episodes=8, seed=2)
    assert (on.evaluation_interval, on.evaluation_duration, on.evaluation_duration_unit) == (
        5, 8, "episodes")
    assert Algorithm._should_create_evaluation_env_runners(on)
    ev = on.get_evaluation_config_object()
    assert (ev.explore, ev.num_envs_per_env_runner, ev.env_config["seed"]) == (
        False, 8, 2 + EVALUATION_SEED_OFFSET)
    assert ev.env_runner_cls is on.env_runner_cls  # the batched runner evaluates too


def test_only_iterations_of_the_interval_are_evaluations(tmp_path):
    """RLlib repeats the last evaluation's results in the iterations after it that do not
    evaluate (interval 2: iteration 3 carries iteration 2's); those are not steps."""
    import pickle

    from rllib_cohet.evaluate import read_trial_evaluations

    evaluation = {"interval": 2, "episodes": 2, "seeds": None, "deterministic": True,
                  "absolute_episodes": None, "write_json": True}
    (tmp_path / "params.json").write_text(json.dumps({
        "seed": 0, "env_config": {"scenario": "navigation"},
        "learner_config_dict": {"rllib_cohet": {"variant": "hetgppo",
                                                "evaluation": evaluation}}}))
    returns = {2: [1.0, 2.0], 3: [1.0, 2.0], 4: [3.0, 4.0]}  # 3: a stale copy of 2
    (tmp_path / "result.json").write_text("".join(json.dumps({
        "training_iteration": it, "num_env_steps_sampled_lifetime": 100 * it,
        **({"evaluation": {"env_runners": {"episode_returns": returns[it]}}}
           if it in returns else {})}) + "\n" for it in (1, 2, 3, 4)))
    for k, it in enumerate((2, 4)):
        ckpt = tmp_path / f"checkpoint_00000{k}"
        ckpt.mkdir()
        (ckpt / "rllib_checkpoint.json").write_text("{}")
        (ckpt / "algorithm_state.pkl").write_bytes(pickle.dumps({"training_iteration": it}))
    trial = read_trial_evaluations(tmp_path)
    assert [(it, count, r) for it, count, r in trial.steps] == [
        (2, 200, (1.0, 2.0)), (4, 400, (3.0, 4.0))]
    assert trial.best_checkpoint().name == "checkpoint_000001"  # mean 3.5 at iteration 4
