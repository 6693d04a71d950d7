"""Faults: a crashed EnvRunner is restarted; a killed ``rllib train`` resumes from a checkpoint."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from waiting import kill_group, run, wait_for

from rllib_cohet.config import build_ppo_config
from rllib_cohet.runs import ITERATION, read_run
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
    config = build_ppo_config(
        "navigation", "cohet_team", num_env_runners=1, num_envs_per_env_runner=4, seed=0,
        **{"max_steps": 50}, **SMALL,
        model_config={"hidden": (16,), "z_dim": 8, "h_dim": 8}, dynamics_hidden=16,
        delay_between_env_runner_restarts_s=0.5,
    )
    algo = config.build_algo()
    runners = algo.env_runner_group

    def runner_pids() -> list[int]:
        return runners.foreach_env_runner(lambda r: os.getpid(), local_env_runner=False)

    def crash_on_next_sample(runner) -> None:  # local: Ray pickles it by value
        """Makes ``runner``'s next ``sample()`` kill its own process, as a crashing env would."""

        def crash(*args, **kwargs):
            os.kill(os.getpid(), signal.SIGKILL)

        runner.sample = crash  # this instance only: the restarted process builds a fresh one

    try:
        first = algo.train()
        assert first["fault_tolerance"]["num_healthy_workers"] == 1
        (old_pid,) = runner_pids()
        # The EnvRunner process dies in the middle of sampling (SIGKILL), so RLlib's sample
        # request fails and it takes the runner out of service; Ray starts a new process for
        # the actor (RLlib sets max_restarts). Killing the actor from outside instead races:
        # a request sent once Ray knows of the restart waits for the new process and succeeds,
        # and RLlib never sees a failure to count.
        runners.foreach_env_runner(crash_on_next_sample, local_env_runner=False)
        results = [algo.train()]
        assert results[0]["fault_tolerance"]["num_healthy_workers"] == 0
        assert results[0]["env_runners"]["num_env_steps_sampled_lifetime"] == 200

        # At each iteration's start RLlib pings the runner (up to 30 s) and takes it back
        # once the new process answers: wait for that iteration, however long the new
        # process takes to start on a busy machine.
        def restored():
            if results[-1]["fault_tolerance"]["num_remote_worker_restarts"] >= 1:
                return results[-1]
            results.append(algo.train())
            return None

        back = wait_for(restored, "restarted EnvRunner back in service", poll_s=0.2)
        assert back["fault_tolerance"]["num_healthy_workers"] == 1
        assert back["fault_tolerance"]["num_remote_worker_restarts"] == 1
        (new_pid,) = runner_pids()
        assert new_pid != old_pid
        # The iteration that took it back sampled with it (the only runner) ...
        assert back["env_runners"]["num_env_steps_sampled_lifetime"] == 400
        after = algo.train()
        assert after["fault_tolerance"]["num_healthy_workers"] == 1
        # ... and it samples again, with the learner's current weights.
        assert after["env_runners"]["num_env_steps_sampled_lifetime"] == 600
        learner_w = algo.get_module("agent_0").state_dict()
        runner_w = runners.foreach_env_runner(
            lambda r: r.module["agent_0"].state_dict(), local_env_runner=False)[0]
        for key, value in runner_w.items():
            assert (learner_w[key].cpu().numpy() == value.cpu().numpy()).all(), key
    finally:
        algo.stop()


def _rows(trial: Path) -> list[dict[str, str]]:
    with open(trial / "progress.csv") as f:
        return list(csv.DictReader(f))


def _iteration(checkpoint: Path) -> int:
    """checkpoint_00000k is the trial's (k+1)-th; with ``--checkpoint-freq 1``, iteration k+1."""
    return int(checkpoint.name.split("_")[1]) + 1


def _on_disk(trial: Path) -> dict[int, float]:
    """{iteration: mtime} of the complete checkpoint folders in ``trial``."""
    return {_iteration(c.parent): c.stat().st_mtime
            for c in trial.glob("checkpoint_*/rllib_checkpoint.json")}


def _recorded(exp_dir: Path) -> int | None:
    """The iteration of the checkpoint that Tune's experiment state names for the one trial.

    ``--resume`` restarts the trial from exactly this checkpoint (0: none recorded yet,
    it restarts from scratch); ``None`` while there is no readable state yet.
    """
    from ray.tune import ExperimentAnalysis

    try:
        (trial,) = ExperimentAnalysis(str(exp_dir)).trials
    except Exception:  # not written yet, or caught while Tune rewrites it
        return None
    return 0 if trial.checkpoint is None else _iteration(Path(trial.checkpoint.path))


STOP = 20  # iterations; about 1 s each on a quiet machine


def test_killed_run_resumes_from_the_last_checkpoint_tune_recorded(tmp_path):
    train = [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(SMOKE),
             "--storage-path", str(tmp_path), "--num-cpus", "1"]
    exp_dir = tmp_path / "smoke"
    log = tmp_path / "killed_run.log"
    with log.open("w") as out:
        proc = subprocess.Popen(
            [*train, "--stop", f'{{"training_iteration": {STOP}}}', "--checkpoint-freq", "1",
             "--set", "checkpoint_config.num_to_keep=null"],
            cwd=ROOT, env=ENV, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
        )
    seen = {"state": None, "recorded": None}

    def resumable_point():
        """A trial with 3 iterations done and a checkpoint in Tune's experiment state."""
        trials = list(exp_dir.glob("smoke_*/progress.csv"))
        states = list(exp_dir.glob("experiment_state-*.json"))
        if not trials or not states or len(_rows(trials[0].parent)) < 3:
            return None
        stat = states[0].stat()
        version = (stat.st_mtime_ns, stat.st_size)
        if seen["state"] != version:  # Tune rewrote its state (every ~10 s): read it
            seen["recorded"] = _recorded(exp_dir)
            if seen["recorded"] is not None:  # else caught mid-write: read it again
                seen["state"] = version
        return trials[0].parent if seen["recorded"] else None

    try:
        trial = wait_for(resumable_point, "3 iterations and a checkpoint in Tune's state",
                         alive=lambda: proc.poll() is None)
    except AssertionError as e:
        raise AssertionError(f"{e}; its output ends:\n{log.read_text()[-3000:]}") from None
    finally:
        kill_group(proc)  # SIGKILL to the whole run: driver, Ray and its workers
    # The trial's logs reach the storage path only with Tune's state (README "Faults and
    # resuming"): `done` is the iterations logged there at the kill.
    done = len(_rows(trial))
    kept = _on_disk(trial)  # checkpoints are written there directly
    recorded = _recorded(exp_dir)  # what --resume reads, as the kill left it
    assert recorded is not None
    # The state names a complete checkpoint, not always the newest one on disk.
    assert 1 <= recorded <= max(kept) < STOP
    assert sorted(kept) == list(range(1, max(kept) + 1))

    resumed = run([*train, "--resume"], cwd=ROOT, env=ENV)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    rows = _rows(trial)
    iterations = [int(r["training_iteration"]) for r in rows]
    since_restore = [int(r["iterations_since_restore"]) for r in rows]
    restart = since_restore.index(1, 1)  # the first row of the resumed process
    # The guarantee: the resumed run continues right after the checkpoint Tune recorded
    # (so at most right after the last one on disk), redoing only the iterations since ...
    assert iterations[restart] == recorded + 1
    assert iterations[:restart] == list(range(1, done + 1))
    assert iterations[restart:] == list(range(recorded + 1, STOP + 1))
    # ... keeps the checkpoints up to the recorded one untouched, writes the rest again,
    # and runs to the stop criterion, with the lifetime counters of the restored checkpoint
    # (the redone iterations are not counted twice).
    final = _on_disk(trial)
    assert sorted(final) == list(range(1, STOP + 1))
    assert {k: final[k] for k in range(1, recorded + 1)} == {
        k: kept[k] for k in range(1, recorded + 1)}
    assert _recorded(exp_dir) == STOP
    steps = [float(r["num_env_steps_sampled_lifetime"]) for r in rows[restart:]]
    assert steps == [200.0 * k for k in range(recorded + 1, STOP + 1)]
    # The logs: a redone iteration has two rows (`rllib plot` and the tables keep the later
    # one); iterations are missing only between the logs' last copy and the recorded
    # checkpoint (none, unless the kill came while Tune was copying its state and logs).
    logged = sorted(set(iterations))
    assert read_run(trial).columns[ITERATION].tolist() == logged
    assert set(range(1, STOP + 1)) - set(logged) == set(range(done + 1, recorded + 1))
