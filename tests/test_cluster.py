"""Cluster runs: the launcher YAMLs pass Ray's validation, and a real head node runs a search.

The last two tests start ``ray start --head`` on 127.0.0.1 with its own ports and temp dir
(once for both) and run a tiny beta search on it the two ways the README tells users: with
``ray job submit``, and as ``ray submit tune_experiments/cluster/local.yaml ...`` runs it on
the head (the script copied to ``~``, then ``python ~/beta_search.py ...`` in the login shell
Ray opens over SSH, after the YAML's own setup commands). Each checks the results it wrote.
The head is stopped by its own process group and temp dir, never with a
bare ``ray stop`` (which would stop every Ray on the machine).
"""

from __future__ import annotations

import contextlib
import copy
import csv
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import yaml
from waiting import kill_group, run, wait_for

ROOT = Path(__file__).resolve().parent.parent
CLUSTER_YAMLS = sorted((ROOT / "tune_experiments" / "cluster").glob("*.yaml"))
RAY = str(Path(sys.executable).with_name("ray"))


@pytest.mark.parametrize("path", CLUSTER_YAMLS, ids=lambda p: p.name)
def test_cluster_yaml_passes_ray_up_validation(path: Path):
    """The checks ``ray up`` runs before it contacts a provider (prepare + schema)."""
    from ray.autoscaler._private.util import prepare_config, validate_config

    raw = yaml.safe_load(path.read_text())
    config = prepare_config(copy.deepcopy(raw))
    validate_config(config)
    commands = " ".join(config["setup_commands"])
    assert "pip install -e ~/rllib-cohet" in commands  # the nodes install this project
    assert config["file_mounts"] == {"~/rllib-cohet": "."}
    head_start = " ".join(config["head_start_ray_commands"])
    assert "--dashboard-host=127.0.0.1" in head_start


def test_ray_validation_rejects_a_broken_cluster_yaml():
    from ray.autoscaler._private.util import prepare_config, validate_config

    raw = yaml.safe_load(CLUSTER_YAMLS[0].read_text())
    raw["max_worker"] = 4  # misspelt max_workers
    with pytest.raises(Exception, match="max_worker"):
        validate_config(prepare_config(raw))


SECRET = re.compile(r"(aws_secret_access_key|aws_access_key_id|password|token|"
                    r"BEGIN [A-Z ]*PRIVATE KEY|AKIA[0-9A-Z]{16})", re.I)


def test_no_credentials_in_committed_yaml():
    files = [*CLUSTER_YAMLS, *ROOT.glob("configs/**/*.yaml")]
    assert len(files) >= 27
    for path in files:
        text = path.read_text()
        assert not SECRET.search(text), f"{path.name}: {SECRET.search(text).group(0)}"


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _start_head(temp_dir: str, env: dict[str, str]) -> tuple[subprocess.Popen, str, int]:
    """``ray start --head --block`` on free ports; returns the process, dashboard URL, GCS port."""
    gcs, dash, client, agent, metrics, node_mgr, obj_mgr, rt_env = _free_ports(8)
    # Worker ports below the kernel's ephemeral range (32768 and up), where the ports above
    # and every outgoing connection come from, so the two cannot collide.
    worker_lo = 20000 + (os.getpid() % 120) * 100
    head = subprocess.Popen(
        [RAY, "start", "--head", "--block", "--node-ip-address=127.0.0.1",
         f"--port={gcs}", "--dashboard-host=127.0.0.1", f"--dashboard-port={dash}",
         f"--ray-client-server-port={client}", f"--dashboard-agent-listen-port={agent}",
         f"--metrics-export-port={metrics}", f"--node-manager-port={node_mgr}",
         f"--object-manager-port={obj_mgr}", f"--runtime-env-agent-port={rt_env}",
         f"--min-worker-port={worker_lo}", f"--max-worker-port={worker_lo + 99}",
         "--num-cpus=2", "--include-dashboard=true", f"--temp-dir={temp_dir}",
         "--disable-usage-stats"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    return head, f"http://127.0.0.1:{dash}", gcs


def _stop_head(head: subprocess.Popen, temp_dir: str) -> None:
    """SIGKILL to the head's process group and to anything else naming its temp dir.

    A throwaway head needs no graceful stop (``ray start --block`` takes over 20 s to
    handle SIGTERM), and a bare ``ray stop`` would stop every Ray on the machine.
    """
    kill_group(head)
    subprocess.run(["pkill", "-9", "-f", temp_dir], check=False)
    shutil.rmtree(temp_dir, ignore_errors=True)


@contextlib.contextmanager
def _ray_head(env: dict[str, str]):
    """A Ray head on 127.0.0.1, private ports and temp dir; yields (dashboard URL, GCS)."""
    for attempt in range(3):
        temp_dir = tempfile.mkdtemp(prefix="rc_head_", dir="/tmp")  # short: socket paths
        head, url, gcs = _start_head(temp_dir, env)

        def job_api_up() -> bool:
            probe = run([RAY, "job", "list", "--address", url], env=env)  # noqa: B023
            return probe.returncode == 0

        try:
            wait_for(job_api_up, "answer from the head's job API", poll_s=2,
                     alive=lambda: head.poll() is None)  # noqa: B023
            break
        except AssertionError:
            exited = head.poll() is not None
            _stop_head(head, temp_dir)
            # A port picked above can be taken by another process before Ray binds it;
            # then `ray start` exits. Try again with new ports.
            if not exited or attempt == 2:
                raise
    try:
        yield url, f"127.0.0.1:{gcs}"
    finally:
        _stop_head(head, temp_dir)


def _head_env(**changes: str) -> dict[str, str]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PATH": f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}", **changes}
    env.pop("RAY_ADDRESS", None)
    return env


@pytest.fixture
def head_node():
    """A Ray head (see :func:`_ray_head`); yields the dashboard URL and the env to reach it."""
    env = _head_env()
    with _ray_head(env) as (url, _):
        yield url, env


def test_ray_job_submit_runs_a_beta_search_on_a_real_head(head_node, tmp_path: Path):
    url, env = head_node
    storage = tmp_path / "results"
    cmd = [RAY, "job", "submit", "--address", url, "--working-dir", str(ROOT),
           "--runtime-env-json", '{"excludes": [".venv", "results", ".git", "*.egg-info"]}',
           "--", sys.executable, "tune_experiments/beta_search.py", "--ray-address", "auto",
           "--config", "configs/smoke.yaml", "--betas", "0", "0.5", "--seeds", "1",
           "--iterations", "2", "--storage-path", str(storage),
           # 100-step episodes, 50 steps per sub-env per iteration: the first episodes end
           # in iteration 2, so iteration 1's result has no return (as with the paper's
           # 200-step episodes), and the table must still find it.
           "--set", "environment.max_steps=100"]

    def submitted():
        submit = run(cmd, env=env)
        out = submit.stdout + submit.stderr
        # The job API answers before the head's job agent is registered (a loaded machine:
        # seconds later). Such a refused request creates no job; try again.
        return None if "No available agent to submit job" in out else (submit, out)

    submit, out = wait_for(submitted, "job agent on the head", poll_s=3)
    assert submit.returncode == 0, out[-4000:]
    assert re.search(r"Job 'raysubmit_\w+' succeeded", out), out[-2000:]
    folder = storage / "smoke_beta_search"
    with open(folder / "beta_search.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(float(r["beta"]), int(r["iterations"]), r["status"]) for r in rows] == [
        (0.0, 2, "ok"), (0.5, 2, "ok")]
    assert all(float(r["intrinsic_reward"]) < 0 for r in rows)  # r_int = -error
    assert all(math.isfinite(float(r["team_return"])) for r in rows)
    assert all(float(r["agent_return"]) == pytest.approx(float(r["team_return"]) / 4)
               for r in rows)
    assert (folder / "beta_search.png").stat().st_size > 10_000
    assert len(list(folder.glob("*/progress.csv"))) == 2


def test_ray_submit_with_local_yaml_runs_the_venvs_python(tmp_path: Path):
    """What ``ray submit local.yaml tune_experiments/beta_search.py -- ...`` does on the head.

    A fresh home stands for the head's: ``~/rllib-cohet`` is this checkout and
    ``~/rllib-cohet-venv`` the installed environment (the YAML's first two setup commands);
    the YAML's other setup commands run there as written, and the head starts with that home.
    Then the script is copied to ``~`` and Ray's own SSH command wrapper
    (``bash --login -c -i 'source ~/.bashrc; ...'``) runs ``python ~/beta_search.py`` with a
    PATH that does not hold the venv: only the YAML's setup can make ``python`` the venv's.
    """
    home = tmp_path / "home"
    home.mkdir()
    (home / "rllib-cohet").symlink_to(ROOT)
    (home / "rllib-cohet-venv").symlink_to(Path(sys.prefix))
    venv_bin = str(Path(sys.executable).parent)
    path = os.pathsep.join(p for p in os.environ.get("PATH", "").split(os.pathsep)
                           if p and Path(p).resolve() != Path(venv_bin).resolve())
    node_env = _head_env(HOME=str(home), PATH=path or "/usr/bin:/bin")
    raw = yaml.safe_load((ROOT / "tune_experiments" / "cluster" / "local.yaml").read_text())
    later = [c for c in raw["setup_commands"] if "venv ~/" not in c and "pip install" not in c]
    assert later, "local.yaml: the setup command that puts the venv on PATH is missing"
    for _ in range(2):  # `ray up` reruns setup commands on every update: idempotent
        for command in later:
            setup = run(["bash", "-c", command], env=node_env)
            assert setup.returncode == 0, setup.stderr[-2000:]
    assert (home / ".bashrc").read_text().count("rllib-cohet-venv/bin") == 1
    shutil.copy(ROOT / "tune_experiments" / "beta_search.py", home / "beta_search.py")
    storage = tmp_path / "results"
    # Ray 2.61 starts a head only with an auth token in ~/.ray: a new one for this home
    # (printed on stdout, which is discarded).
    token = run([RAY, "get-auth-token", "--generate"], env=_head_env(HOME=str(home)))
    assert token.returncode == 0, token.stderr[-2000:]
    with _ray_head(_head_env(HOME=str(home))) as (_, gcs):
        node_env["RAY_ADDRESS"] = gcs  # --ray-address auto finds this head, no other
        proc = _ray_submit_on_head(node_env, home, storage)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    assert f"python: {home / 'rllib-cohet-venv'}\n" in proc.stdout  # the venv's python ran
    assert re.search(r"iter +1/1 .* ETA 0s", proc.stdout), out[-2000:]
    assert "ended: trials 1/1 done, ETA 0s" in proc.stdout
    with open(storage / "smoke_beta_search" / "beta_search.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(float(r["beta"]), int(r["iterations"]), r["status"]) for r in rows] == [
        (0.5, 1, "ok")]


def _ray_submit_on_head(node_env: dict[str, str], home: Path, storage: Path):
    from ray.autoscaler._private.command_runner import _with_interactive

    # Exactly the command `ray submit` builds ("python ~/<script> <args after -->").
    cmd = ("python ~/beta_search.py --ray-address auto --config configs/smoke.yaml --betas 0.5 "
           f"--seeds 1 --iterations 1 --storage-path {storage} "
           "&& python -c 'import sys; print(\"python:\", sys.prefix)'")
    return run(" ".join(_with_interactive(cmd)), shell=True, cwd=home, env=node_env)
