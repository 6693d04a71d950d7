"""Faults: a crashed EnvRunner is restarted; a killed ``rllib train`` resumes from a checkpoint."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rllib_cohet.config import build_ppo_config
from rllib_cohet.settings import FaultToleranceSettings

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
SMALL = {"train_batch_size_per_learner": 200, "minibatch_size": 200, "num_epochs": 1}


def test_fault_tolerance_is_on_by_default():
    config = build_ppo_config("navigation", "hetgppo")
    assert config.restart_failed_env_runners is True
    assert config.ignore_env_runner_failures is False
    assert config.delay_between_env_runner_restarts_s == (
        FaultToleranceSettings.defaults()["delay_between_env_runner_restarts_s"])
    custom = build_ppo_config("navigation", "hetgppo",
                              restart_failed_env_runners=False)
    assert custom.restart_failed_env_runners is False


def test_unknown_fault_tolerance_key_is_an_error():
    with pytest.raises(ValueError, match="restart_failed_workers"):
        build_ppo_config("navigation", "hetgppo",
                         restart_failed_workers=True)


def test_crashed_env_runner_is_restarted_and_training_goes_on(ray_session):
    import ray

    config = build_ppo_config(
        "navigation", "cohet_team", num_env_runners=1, num_envs_per_env_runner=4, seed=0,
        **{"max_steps": 50}, **SMALL,
        model_config={"hidden": (16,), "z_dim": 8, "h_dim": 8}, dynamics_hidden=16,
        delay_between_env_runner_restarts_s=0.5,
    )
    algo = config.build_algo()
    try:
        first = algo.train()
        assert first["fault_tolerance"]["num_healthy_workers"] == 1
        (actor,) = algo.env_runner_group._worker_manager.actors().values()
        # The EnvRunner process dies (SIGKILL); Ray may restart it (RLlib sets max_restarts).
        ray.kill(actor, no_restart=False)
        # Ray starts a new process for it; RLlib probes it back in at an iteration's start.
        # Time-based, since a loaded machine takes longer to start a Python process.
        restarts, results, deadline = 0, [], time.time() + 180
        while time.time() < deadline:
            results.append(algo.train())
            restarts = results[-1]["fault_tolerance"]["num_remote_worker_restarts"]
            if restarts and results[-1]["fault_tolerance"]["num_healthy_workers"] == 1:
                break
            time.sleep(1.0)
        assert restarts >= 1, [r["fault_tolerance"] for r in results]
        before = results[-1]["env_runners"]["num_env_steps_sampled_lifetime"]
        after = algo.train()
        assert after["fault_tolerance"]["num_healthy_workers"] == 1
        # The restarted runner samples again, with the learner's current weights.
        assert after["env_runners"]["num_env_steps_sampled_lifetime"] == before + 200
        learner_w = algo.get_module("agent_0").state_dict()
        runner_w = algo.env_runner_group.foreach_env_runner(
            lambda r: r.module["agent_0"].state_dict(), local_env_runner=False)[0]
        for key, value in runner_w.items():
            assert (learner_w[key].cpu().numpy() == value.cpu().numpy()).all(), key
    finally:
        algo.stop()


def _rows(trial: Path) -> list[dict[str, str]]:
    with open(trial / "progress.csv") as f:
        return list(csv.DictReader(f))


def test_killed_run_resumes_from_its_last_checkpoint(tmp_path):
    train = [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(SMOKE),
             "--storage-path", str(tmp_path), "--num-cpus", "1"]
    proc = subprocess.Popen(
        [*train, "--stop", '{"training_iteration": 20}', "--checkpoint-freq", "1",
         "--set", "checkpoint_config.num_to_keep=null"],
        cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 180
    trial = None
    try:
        while time.time() < deadline:
            trials = list((tmp_path / "smoke").glob("smoke_*/progress.csv"))
            if trials and len(_rows(trials[0].parent)) >= 3:
                trial = trials[0].parent
                break
            assert proc.poll() is None, "training ended before it could be killed"
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole run: driver, Ray and its workers
        proc.wait()
    assert trial is not None, "no 3 iterations within 180 s"
    checkpoints = sorted(trial.glob("checkpoint_*"))
    done_before_kill = len(_rows(trial))
    assert done_before_kill < 20
    # checkpoint_00000k is the (k+1)-th; with --checkpoint-freq 1, iteration k+1.
    last_checkpointed = int(checkpoints[-1].name.split("_")[1]) + 1
    assert last_checkpointed >= done_before_kill - 1

    resumed = subprocess.run([*train, "--resume"], cwd=ROOT, env=ENV, capture_output=True,
                             text=True, timeout=240)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    rows = _rows(trial)
    iterations = [int(r["training_iteration"]) for r in rows]
    since_restore = [int(r["iterations_since_restore"]) for r in rows]
    restart = since_restore.index(1, 1)  # the first row of the resumed process
    # It continued right after the last checkpoint, and ran to the stop criterion.
    assert iterations[restart] == last_checkpointed + 1
    assert iterations[-1] == 20
    assert sorted(set(iterations)) == list(range(1, 21))
    # Nothing completed and checkpointed before the kill was redone from scratch.
    assert iterations[:restart] == list(range(1, restart + 1))
    steps = {int(r["training_iteration"]): float(r["num_env_steps_sampled_lifetime"])
             for r in rows}
    assert steps[20] == 20 * 200
