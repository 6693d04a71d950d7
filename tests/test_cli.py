"""The ``rllib`` CLI: a real smoke run through Tune, evaluation, and every bad-input case."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_errors import run_bad
from waiting import run

# Imported here, outside any capsys capture: Ray and RLlib bind their log handlers to
# sys.stderr on import, and one bound to a test's (later closed) capture stream would print
# "--- Logging error --- Traceback ..." into every later test's stderr.
import rllib_cohet.config  # noqa: F401
import rllib_cohet.ray_start  # noqa: F401
from rllib_cohet import cli

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "RAY_DEDUP_LOGS": "0"}


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    """``python -m rllib_cohet.cli train -f configs/smoke.yaml`` for one iteration."""
    storage = tmp_path_factory.mktemp("results")
    proc = run(
        [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(SMOKE),
         "--stop", '{"training_iteration": 1}', "--storage-path", str(storage)],
        cwd=ROOT, env=ENV,
    )
    return proc, storage


def test_train_writes_tune_outputs_and_a_checkpoint(smoke_run):
    proc, storage = smoke_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    (trial,) = (storage / "smoke").glob("smoke_*")
    with open(trial / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["training_iteration"]) for r in rows] == [1]
    assert float(rows[0]["num_env_steps_sampled_lifetime"]) == 200
    assert (trial / "result.json").stat().st_size > 0
    assert list(trial.glob("events.out.tfevents.*"))
    assert (trial / "checkpoint_000000" / "rllib_checkpoint.json").is_file()
    assert re.search(r"\[smoke_\w+\] iter +1/1 +env_steps +200 .* ETA 0s$", proc.stdout, re.M)


def test_evaluate_prints_agent_and_team_returns(smoke_run, ray_session, capsys):
    _, storage = smoke_run
    assert cli.main(["evaluate", str(storage / "smoke"), "--episodes", "5"]) == 0
    out = capsys.readouterr().out
    assert "5 episodes, deterministic" in out
    means = dict(re.findall(r"^  (\S+(?: \S+)?) +return +(-?[\d.]+) \+- [\d.]+$", out, re.M))
    assert set(means) == {"agent_0", "agent_1", "agent_2", "agent_3", "team (sum)",
                          "agent mean"}
    agents = sum(float(means[f"agent_{k}"]) for k in range(4))
    assert float(means["team (sum)"]) == pytest.approx(agents, abs=1e-3)


def test_tensorboard_events_hold_the_per_agent_cohet_metrics(smoke_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _, storage = smoke_run
    (trial,) = (storage / "smoke").glob("smoke_*")
    events = EventAccumulator(str(trial)).Reload()
    tags = set(events.Tags()["scalars"])
    for k in range(4):
        for name in ("intrinsic_reward_raw_mean", "intrinsic_reward_added_mean",
                     "extrinsic_reward_mean", "dynamics_loss"):
            assert f"ray/tune/learners/agent_{k}/{name}" in tags
        for old in ("intrinsic_reward_mean", "weighted_intrinsic_reward_mean"):  # one name each
            assert f"ray/tune/learners/agent_{k}/{old}" not in tags
    (r_int,) = events.Scalars("ray/tune/learners/agent_0/intrinsic_reward_raw_mean")
    assert r_int.value < 0  # r_int is minus a prediction error
    assert "ray/tune/env_runners/team_episode_return_mean" in tags


def test_render_writes_an_animated_gif(smoke_run, ray_session, tmp_path, capsys):
    from PIL import Image, ImageChops

    _, storage = smoke_run
    out = tmp_path / "episode.gif"
    assert cli.main(["render", str(storage / "smoke"), "--out", str(out), "--size", "96"]) == 0
    assert f"wrote {out}: 51 frames 96x96" in capsys.readouterr().out  # 50 steps + the reset
    gif = Image.open(out)
    assert (gif.n_frames, gif.size) == (51, (96, 96))
    first = gif.convert("RGB")
    gif.seek(50)
    assert ImageChops.difference(first, gif.convert("RGB")).getbbox() is not None  # it moved


def test_render_writes_an_mp4_whose_frames_read_back(smoke_run, ray_session, tmp_path, capsys):
    import imageio_ffmpeg

    _, storage = smoke_run
    out = tmp_path / "episode.mp4"
    assert cli.main(["render", str(storage / "smoke"), "--out", str(out), "--size", "97",
                     "--steps", "19", "--fps", "10"]) == 0
    assert f"wrote {out}: 20 frames 96x96" in capsys.readouterr().out  # 97 -> even 96
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert (frames, seconds) == (20, pytest.approx(2.0, abs=0.05))
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (96, 96) and meta["codec"] == "h264"
    first = np.frombuffer(next(reader), np.uint8)
    assert first.size == 96 * 96 * 3 and first.std() > 0  # a drawn scene, not a blank frame


def test_plot_writes_learning_curves_of_a_run(smoke_run, tmp_path, capsys):
    _, storage = smoke_run
    assert cli.main(["plot", str(storage / "smoke"), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "smoke/cohet_team seed 0 (1 it)" in out
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "navigation_dynamics_loss.png", "navigation_intrinsic_reward.png",
        "navigation_team_return.png"]


# ---------------------------------------------------------------- bad input: exit 2


def _experiment(**changes) -> dict:
    body = {"env": "navigation", "run": "PPO", "stop": {"training_iteration": 1},
            "config": {"train_batch_size_per_learner": 200, "minibatch_size": 200},
            "runner": {"num_envs_per_env_runner": 4}, "variant": "cohet_team"}
    for key, value in changes.items():
        section, _, sub = key.partition("__")
        if sub:
            body.setdefault(section, {})[sub] = value
        else:
            body[section] = value
    return {"exp": body}


BAD_FILES = {
    "unknown top-level key": (_experiment(stpo={"training_iteration": 1}),
                              "unknown key stpo in the experiment; did you mean stop?"),
    "unknown config key": (_experiment(config__lamda=0.9),
                           "unknown key config.lamda in config; did you mean config.lambda"),
    "unknown intrinsic key": (
        _experiment(intrinsic__bta=0.1),
        "unknown key intrinsic.bta in intrinsic; did you mean intrinsic.beta?"),
    "key of the old layout": (_experiment(cohet__beta=0.1),
                              "cohet.beta is this project's old layout; use intrinsic.beta"),
    "unknown key of the old layout": (_experiment(cohet__bta=0.1),
                                      "cohet: is this project's old layout; its keys are now"),
    "unknown checkpoint key": (_experiment(checkpoint_config={"num_to_kep": 2}),
                               "did you mean checkpoint_config.num_to_keep?"),
    "legacy num_sgd_iter": (_experiment(config__num_sgd_iter=10),
                            "config.num_sgd_iter is an old-API-stack key that RLlib's new "
                            "stack ignores; use config.num_epochs"),
    "legacy sgd_minibatch_size": (_experiment(config__sgd_minibatch_size=10),
                                  "use config.minibatch_size"),
    "legacy model": (_experiment(config__model={"fcnet_hiddens": [64]}),
                     "use policy.model_config"),
    "legacy num_workers": (_experiment(config__num_workers=2), "use runner.num_env_runners"),
    "legacy recreate_failed_workers": (_experiment(config__recreate_failed_workers=True),
                                       "use fault_tolerance.restart_failed_env_runners"),
    "wrong type restart delay": (
        _experiment(fault_tolerance__delay_between_env_runner_restarts_s="x"),
        "fault_tolerance.delay_between_env_runner_restarts_s must be a number"),
    "legacy train_batch_size": (_experiment(config__train_batch_size=4000),
                                "use config.train_batch_size_per_learner"),
    "derived rollout_fragment_length": (_experiment(config__rollout_fragment_length=50),
                                        "build_ppo_config derives it"),
    "legacy tune.run key": (_experiment(checkpoint_freq=5),
                            "use checkpoint_config.checkpoint_frequency"),
    "legacy stop metric": (_experiment(stop={"timesteps_total": 1000}),
                           "use stop.num_env_steps_sampled_lifetime"),
    "lambda twice": (_experiment(config__lambda=0.9, config__lambda_=0.9),
                     "config.lambda and config.lambda_ are the same setting"),
    "wrong type lr": (_experiment(config__lr="fast"),
                      "config.lr must be a number > 0 or a schedule"),
    "wrong type num_epochs": (_experiment(config__num_epochs=2.5),
                              "config.num_epochs must be an integer >= 1, got 2.5"),
    "wrong type beta": (_experiment(intrinsic__beta="big"), "intrinsic.beta must be a number"),
    "unknown scenario": (_experiment(env="navigaton"),
                         "Unknown scenario 'navigaton'. Did you mean 'navigation'?"),
    "unknown variant": (_experiment(variant="cohet_tem"),
                        "variant 'cohet_tem' is not a variant; did you mean 'cohet_team'?"),
    "beta < 0": (_experiment(intrinsic__beta=-0.1),
                 "intrinsic.beta must be a number >= 0, got -0.1"),
    "unknown beta_mode": (_experiment(intrinsic__beta_mode="pct"),
                          "intrinsic.beta_mode must be one of ['plain', 'percent'], got 'pct'"),
    "beta < 0 in percent mode": (_experiment(intrinsic__beta_mode="percent", intrinsic__beta=-20),
                                 "intrinsic.beta must be a number >= 0, got -20"),
    "loss dims outside the obs": (_experiment(intrinsic__dynamics_loss_dims=[4, 40]),
                                  "intrinsic.dynamics_loss_dims [4, 40] is outside the "
                                  "navigation observation (18 dims)"),
    "loss dims reversed": (_experiment(intrinsic__dynamics_loss_dims=[6, 0]),
                           "intrinsic.dynamics_loss_dims [6, 0] is outside"),
    "loss dims wrong type": (_experiment(intrinsic__dynamics_loss_dims=[0.5, 3]),
                             "intrinsic.dynamics_loss_dims must be a [start, stop) pair of "
                             "integers or null"),
    "beta_mode on hetgppo": (_experiment(variant="hetgppo", intrinsic={"beta_mode": "percent"}),
                             "intrinsic.beta_mode only applies to the CoHet variants"),
    "comm_radius 0": (_experiment(policy__comm_radius=0),
                      "policy.comm_radius must be a number > 0 or null, got 0"),
    "comm_radius < 0": (_experiment(policy__comm_radius=-1.0),
                        "policy.comm_radius must be a number > 0"),
    "cohet setting on hetgppo": (_experiment(variant="hetgppo", intrinsic={"beta": 0.1}),
                                 "intrinsic.beta only applies to the CoHet variants"),
    "comm_radius on ippo": (_experiment(variant="ippo", policy={"comm_radius": 0.3}),
                            "policy.comm_radius has no effect with variant 'ippo'"),
    "ippo_mlp model key": (_experiment(variant="ippo_mlp",
                                       policy={"model_config": {"fcnet_hidden": 1}}),
                           "did you mean 'fcnet_hiddens'?"),
    "critic both": (_experiment(policy__model_config={"critic": "both"}),
                    "policy.model_config.critic must be one of ['shared', 'separate'], got 'both'"),
    "node_velocity not a bool": (_experiment(variant="ippo",
                                             policy={"model_config": {"node_velocity": "yes"}}),
                                 "policy.model_config.node_velocity must be true or false, "
                                 "got 'yes'"),
    "scenario kwarg": (_experiment(environment__scenario_kwargs={"n_agent": 3}),
                       "Unknown kwarg 'n_agent' for scenario 'navigation'."),
    "heterogeneity trait": (_experiment(environment__heterogeneity={"radiuss": 0.1}),
                            "Unknown trait 'radiuss'. Did you mean 'radius'?"),
    "batch not a multiple of envs": (_experiment(runner__num_envs_per_env_runner=60),
                                     "make config.train_batch_size_per_learner a multiple "
                                     "of runner.num_envs_per_env_runner x max(1, "
                                     "runner.num_env_runners) = 60"),
    "sharing some": (_experiment(policy__sharing="some"),
                     "policy.sharing must be one of ['none', 'all'], got 'some'"),
    "group of an unknown agent": (
        _experiment(policy__groups={"fast": ["agent_0", "agent_9"]}),
        "policy.groups.fast names ['agent_9'], not agents of this scenario; valid agent ids: "
        "['agent_0', 'agent_1', 'agent_2', 'agent_3']"),
    "agent in two groups": (
        _experiment(policy__groups={"a": ["agent_0", "agent_1"], "b": ["agent_1", "agent_2"]}),
        "policy.groups: agent 'agent_1' is in two groups ('a' and 'b')"),
    "sharing all and groups": (
        _experiment(policy__sharing="all", policy__groups={"a": ["agent_0", "agent_1"]}),
        "with policy.sharing 'all' remove one of them"),
    "sharing without a joint policy": (
        _experiment(variant="ippo_mlp", policy={"sharing": "all"}),
        "policy.sharing/policy.groups need a joint policy (policy.name one of ['hetgppo', "
        "'ippo'])"),
    "non-PPO run": (_experiment(run="APPO"), "run: 'APPO' is not supported"),
    "missing env": ({"exp": {"run": "PPO"}}, "experiment 'exp' has no env: key"),
    "two experiments": ({"a": {}, "b": {}}, "expected one top-level experiment name"),
}




@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_experiment_file_exits_2_with_the_fix(case, tmp_path, capsys, monkeypatch):
    data, expected = BAD_FILES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    line = run_bad(["train", "-f", str(path)], capsys, monkeypatch)
    assert expected in line
    assert str(path) in line  # the message says which file


@pytest.mark.parametrize(
    "flags, expected",
    [
        (["--set", "config.lr"], "expected KEY=VALUE with a dotted key"),
        (["--set", "=3"], "expected KEY=VALUE"),
        (["--set", "config..lr=1"], "empty part in the dotted key"),
        (["--set", "config.lr="], "no value after '='"),
        (["--set", "run.x=1"], "run is 'PPO', not a mapping"),
        (["--set", "config.lr=[1, 2"], "invalid YAML"),
        (["--set", "config.num_sgd_iter=3"], "use config.num_epochs"),
        (["--set", "intrinsic.beta=-1"], "intrinsic.beta must be a number >= 0, got -1"),
        (["--set", "cohet.beta=0.1"], "--set: cohet.beta is this project's old layout; use "
                                      "intrinsic.beta"),
        (["--set", "intrinsic.beta_mode=pct"], "intrinsic.beta_mode must be one of"),
        (["--set", "intrinsic.dynamics_loss_dims=[0, 99]"],
         "intrinsic.dynamics_loss_dims [0, 99]"),
        (["--stop", "{training_iteration: 1}"], "--stop is not valid JSON"),
        (["--num-samples", "0"], "--num-samples must be >= 1"),
        (["--resume"], "--resume: no Tune experiment to resume"),
    ],
)
def test_bad_flags_exit_2(flags, expected, tmp_path, capsys, monkeypatch):
    args = ["train", "-f", str(SMOKE), "--storage-path", str(tmp_path), *flags]
    assert expected in run_bad(args, capsys, monkeypatch)


def test_bad_files_exit_2(tmp_path, capsys, monkeypatch):
    assert "cannot read" in run_bad(["train", "-f", str(tmp_path / "nope.yaml")],
                                     capsys, monkeypatch)
    dup = tmp_path / "dup.yaml"
    dup.write_text("exp:\n  env: navigation\n  env: sampling\n")
    assert "key 'env' is given twice (line 3)" in run_bad(["train", "-f", str(dup)],
                                                          capsys, monkeypatch)
    ev = run_bad(["evaluate", str(tmp_path)], capsys, monkeypatch)
    assert "no RLlib checkpoint" in ev
    assert "no RLlib checkpoint" in run_bad(["render", str(tmp_path)], capsys, monkeypatch)
    assert "--out must end in .gif or .mp4, got 'x.avi'" in run_bad(
        ["render", str(tmp_path), "--out", "x.avi"], capsys, monkeypatch)
    assert "--size must be in 16..2000" in run_bad(
        ["render", str(tmp_path), "--size", "0"], capsys, monkeypatch)
    assert "no Tune trial (result.json / progress.csv)" in run_bad(["plot", str(tmp_path)], capsys,
                                                      monkeypatch)


def test_subprocess_error_is_one_line_and_never_imports_ray(tmp_path):
    """The real process: exit 2, exactly one stderr line, no traceback, Ray not imported."""
    path = tmp_path / "legacy.yaml"
    path.write_text(yaml.safe_dump(_experiment(config__num_sgd_iter=10)))
    code = (
        "import sys; from rllib_cohet.cli import main; rc = main(sys.argv[1:]); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'ray')); sys.exit(rc)"
    )
    proc = run([sys.executable, "-c", code, "train", "-f", str(path)], env=ENV)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"rllib: error: {path}: config.num_sgd_iter is an old-API-stack key that RLlib's new "
        f"stack ignores; use config.num_epochs"
    ]
    assert proc.stdout.strip() == "[]"


def test_num_samples_with_a_seed_become_seed_replicates():
    from ray import tune

    from rllib_cohet.experiment import build_config, load_experiment
    from rllib_cohet.train import param_space

    exp = load_experiment(SMOKE)
    config = build_config(exp)
    assert param_space(config, exp, 3)["seed"] == tune.grid_search([0, 1, 2])
    assert param_space(config, exp, 1)["seed"] == 0
