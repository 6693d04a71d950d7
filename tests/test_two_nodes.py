"""Two Ray nodes, one of them lost: its trial continues from its checkpoint on the other.

A head (``ray start --head``) and a second node (``ray start --address``) run on 127.0.0.1,
one CPU each, with their own ports and temp dirs, each ``ray start --block`` in its own
process group. ``rllib train --ray-address`` runs two smoke trials on them (one CPU each: one
trial per node), checkpointing every iteration; once both have checkpoints, the second
node's process group gets SIGKILL. Tune (``fault_tolerance.max_trial_failures``, default 3)
restarts the lost trial from its last checkpoint on the head once the head's CPU is free
(its own trial done), reading the checkpoint from the storage path both nodes share (a local
folder: they are one machine). Where each trial ran is read from the trainable's ``pid`` in
``result.json``: its parent is the raylet of the node it ran on (``--node_id`` on the
raylet's command line). The nodes are stopped by their process groups and temp dirs, never
by a bare ``ray stop`` (which would stop every Ray on the machine).
"""

from __future__ import annotations

import contextlib
import csv
import json
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from test_cluster import RAY, _free_ports, _head_env, _stop_head
from waiting import kill_group, wait_for

from rllib_cohet.experiment import build_config, load_experiment
from rllib_cohet.settings import ExperimentError

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"
RLLIB = str(Path(sys.executable).with_name("rllib"))
STOP = 8  # iterations per trial; about 1.5 s each on a quiet machine
KILL_AFTER = 3  # checkpoints of each trial on disk when the second node is killed
STEPS_PER_ITERATION = 200  # smoke.yaml's train_batch_size_per_learner


def _processes() -> dict[int, tuple[int, int]]:
    """``{pid: (parent pid, process group)}`` of every process (Linux ``/proc``)."""
    table = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:  # ended meanwhile
            continue
        fields = text[text.rindex(")") + 2:].split()  # state, ppid, pgrp, ...
        table[int(stat.parent.name)] = (int(fields[1]), int(fields[2]))
    return table


class Node:
    """One ``ray start --block`` on 127.0.0.1 with one CPU, in its own process group.

    Args:
        name: For messages ("head", "second node").
        env: The environment of the node's processes (and so of its workers).
        log: Where ``ray start`` writes its output.
        head: The head's GCS address; ``None`` starts a head.
        worker_ports: The first of 50 ports for the node's workers.
    """

    def __init__(self, name: str, env: dict[str, str], log: Path, head: str | None,
                 worker_ports: int) -> None:
        self.name, self.log = name, log
        self.temp_dir = tempfile.mkdtemp(prefix="rc_node_", dir="/tmp")  # short: socket paths
        gcs, dash, client, agent, metrics, node_mgr, obj_mgr, rt_env = _free_ports(8)
        args = [RAY, "start", "--block", "--node-ip-address=127.0.0.1", "--num-cpus=1",
                f"--temp-dir={self.temp_dir}", f"--dashboard-agent-listen-port={agent}",
                f"--metrics-export-port={metrics}", f"--node-manager-port={node_mgr}",
                f"--object-manager-port={obj_mgr}", f"--runtime-env-agent-port={rt_env}",
                f"--min-worker-port={worker_ports}", f"--max-worker-port={worker_ports + 49}",
                "--disable-usage-stats"]
        if head is None:
            args += ["--head", f"--port={gcs}", "--include-dashboard=false",
                     "--dashboard-host=127.0.0.1", f"--dashboard-port={dash}",
                     f"--ray-client-server-port={client}"]
            self.address = f"127.0.0.1:{gcs}"
        else:
            args.append(f"--address={head}")
            self.address = head
        with log.open("w") as out:
            self.proc = subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT,
                                         start_new_session=True)

    def started(self) -> bool:
        return "Ray runtime started" in self.log.read_text()

    def members(self) -> list[int]:
        """The processes of the node's process group (``ray start``, raylet, agents...)."""
        return [pid for pid, (_, group) in _processes().items() if group == self.proc.pid]

    def raylet(self) -> tuple[int, str]:
        """The raylet's pid and the node id it registered with."""
        for pid in self.members():
            try:
                if Path(f"/proc/{pid}/comm").read_text().strip() == "raylet":
                    argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
                    return pid, next(a.split("=", 1)[1] for a in argv
                                     if a.startswith("--node_id="))
            except OSError:
                continue
        raise AssertionError(f"the {self.name} has no raylet; its log ends:\n"
                             f"{self.log.read_text()[-2000:]}")

    def stop(self) -> None:
        _stop_head(self.proc, self.temp_dir)


@contextlib.contextmanager
def _node(name: str, env: dict[str, str], log: Path, head: str | None, worker_ports: int):
    """A started :class:`Node` (new ports if ``ray start`` exits: a picked port was taken)."""
    for attempt in range(3):
        node = Node(name, env, log, head, worker_ports)
        try:
            wait_for(node.started, f"'Ray runtime started' from the {name}", poll_s=1,
                     alive=lambda: node.proc.poll() is None)  # noqa: B023
            break
        except AssertionError as e:
            exited = node.proc.poll() is not None
            node.stop()
            if not exited or attempt == 2:
                raise AssertionError(f"{e}; its log ends:\n{log.read_text()[-2000:]}") from None
    try:
        yield node
    finally:
        node.stop()


def _results(trial: Path) -> list[dict]:
    return [json.loads(line) for line in (trial / "result.json").read_text().splitlines()]


def _progress_iterations(trial: Path) -> list[int]:
    with open(trial / "progress.csv") as f:
        return [int(row["training_iteration"]) for row in csv.DictReader(f)]


def _checkpoints(trial: Path) -> dict[str, int]:
    """``{checkpoint folder: the training_iteration stored in it}``, complete ones only."""
    out = {}
    for state in trial.glob("checkpoint_*/algorithm_state.pkl"):
        if (state.parent / "rllib_checkpoint.json").is_file():
            with state.open("rb") as f:
                out[state.parent.name] = pickle.load(f)["training_iteration"]
    return out


def test_max_trial_failures_is_a_setting_for_tune_not_rllib():
    """Tune's ``FailureConfig(max_failures=...)``; the rest of the section is RLlib's."""
    exp = load_experiment(SMOKE)
    assert exp.settings.fault_tolerance.max_trial_failures == 3
    unlimited = load_experiment(SMOKE, ["fault_tolerance.max_trial_failures=-1"])
    assert unlimited.settings.fault_tolerance.max_trial_failures == -1
    assert "max_trial_failures" not in build_config(unlimited).to_dict()
    with pytest.raises(ExperimentError, match=r"fault_tolerance\.max_trial_failures must be an "
                       r"integer >= -1, got -2"):
        load_experiment(SMOKE, ["fault_tolerance.max_trial_failures=-2"])


@pytest.mark.slow  # about 2 minutes on a busy 2-core machine: two Ray nodes, two trials
def test_trial_of_a_killed_node_continues_from_its_checkpoint_on_the_other(tmp_path: Path):
    env = _head_env(PYTHONPATH=str(ROOT))
    storage = tmp_path / "results"  # seen by both nodes (on a cluster: NFS or s3://)
    exp_dir = storage / "smoke"
    ports = 20000 + (sum(map(ord, tmp_path.name)) % 120) * 100  # below the ephemeral range
    where: dict[int, str] = {}  # pid of a raylet's child -> "head" / "second node"

    def observe(nodes: list[Node]) -> None:
        """Records which node each worker process runs on (its parent is that raylet)."""
        raylets = {}
        for node in nodes:
            with contextlib.suppress(AssertionError):
                raylets[node.raylet()[0]] = node.name
        for pid, (parent, _) in _processes().items():
            if parent in raylets:
                where.setdefault(pid, raylets[parent])

    with (_node("head", env, tmp_path / "head.log", None, ports) as head,
          _node("second node", env, tmp_path / "second.log", head.address, ports + 50)
          as second):
        assert head.raylet()[1] != second.raylet()[1]
        log = tmp_path / "train.log"
        with log.open("w") as out:
            train = subprocess.Popen(
                [RLLIB, "train", "-f", str(SMOKE), "--ray-address", head.address,
                 "--num-samples", "2", "--storage-path", str(storage),
                 "--stop", f'{{"training_iteration": {STOP}}}', "--checkpoint-freq", "1",
                 "--set", "checkpoint_config.num_to_keep=null"],
                cwd=tmp_path, env=env, stdout=out, stderr=subprocess.STDOUT,
                start_new_session=True)

        def output() -> str:
            return f"; rllib train's output ends:\n{log.read_text()[-3000:]}"

        def both_checkpointed() -> bool:
            observe([head, second])
            trials = list(exp_dir.glob("smoke_*"))
            return len(trials) == 2 and all(
                len(_checkpoints(t)) >= KILL_AFTER for t in trials)

        try:
            try:
                wait_for(both_checkpointed, f"{KILL_AFTER} checkpoints of both trials",
                         alive=lambda: train.poll() is None)
                lost = {pid for pid, name in where.items() if name == second.name}
                assert lost, f"nothing ran on the second node{output()}"
                doomed = set(second.members()) | lost
                kill_group(second.proc)  # SIGKILL: ray start, its raylet and agents
                # Its workers (each in a process group of its own) exit with their raylet.
                wait_for(lambda: not doomed & set(_processes()),
                         "end of the second node's processes")
                wait_for(lambda: observe([head]) or train.poll() is not None,
                         "end of rllib train", poll_s=1)
            except AssertionError as e:
                raise AssertionError(f"{e}{output()}") from None
        finally:
            kill_group(train)
        assert train.returncode == 0, output()

    trials = sorted(exp_dir.glob("smoke_*"))
    assert len(trials) == 2
    rows = {t.name: _results(t) for t in trials}
    nodes = {t: [where.get(r["pid"], f"unknown pid {r['pid']}") for r in rs]
             for t, rs in rows.items()}
    # One trial per node at the start; the one on the second node is the lost one.
    (lost_trial,) = [t for t, ns in nodes.items() if ns[0] == second.name]
    (kept_trial,) = [t for t, ns in nodes.items() if ns[0] == head.name]
    assert set(nodes[kept_trial]) == {head.name}, nodes  # never interrupted
    iterations = {t: [r["training_iteration"] for r in rs] for t, rs in rows.items()}
    assert iterations[kept_trial] == list(range(1, STOP + 1))

    # The lost trial: iterations 1..k on the second node, then, on the head, from the
    # checkpoint Tune restored (c <= k: at most the one iteration after it is redone) to
    # the end, with the checkpoint's counters (training_iteration, lifetime env steps).
    assert head.name in nodes[lost_trial], f"the trial ended before its node was lost: {nodes}"
    moved = nodes[lost_trial].index(head.name)
    assert set(nodes[lost_trial][:moved]) == {second.name}, nodes
    assert set(nodes[lost_trial][moved:]) == {head.name}, nodes
    before, after = iterations[lost_trial][:moved], iterations[lost_trial][moved:]
    restored = after[0] - 1  # the iteration of the checkpoint the trial restarted from
    assert before == list(range(1, len(before) + 1))
    assert KILL_AFTER - 1 <= restored <= len(before), iterations  # not from 1, no gap
    assert after == list(range(restored + 1, STOP + 1)), iterations
    assert rows[lost_trial][moved]["iterations_since_restore"] == 1  # a new process
    for rs in rows.values():
        assert [r["num_env_steps_sampled_lifetime"] for r in rs] == [
            STEPS_PER_ITERATION * r["training_iteration"] for r in rs]

    for trial in trials:
        # progress.csv: the same rows as result.json (a redone iteration twice), and every
        # iteration has its checkpoint (checkpoint_00000k: iteration k + 1).
        assert _progress_iterations(trial) == iterations[trial.name]
        assert _checkpoints(trial) == {f"checkpoint_{k:06d}": k + 1 for k in range(STOP)}
