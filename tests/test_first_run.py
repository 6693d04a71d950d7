"""README command 1 as a new user sees it: only the table, the iteration lines and the closing
lines; ``-v`` brings Ray's, RLlib's and Tune's own notices back (:mod:`rllib_cohet.quiet`)."""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from waiting import run

from rllib_cohet import quiet

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: RLlib's deprecation notice that its own ``RLModule.__init__`` causes (silenced by default).
RLMODULE_CONFIG = "`RLModule(config=[RLModuleConfig object])` has been deprecated"


@pytest.fixture(scope="module")
def first_run(tmp_path_factory) -> tuple[subprocess.CompletedProcess, str, Path]:
    """``rllib train -f configs/smoke.yaml`` (README command 1), outputs in a tmp folder."""
    storage = tmp_path_factory.mktemp("first_run")
    proc = run([sys.executable, "-m", "rllib_cohet.cli", "train", "-f", "configs/smoke.yaml",
                "--storage-path", str(storage)], cwd=ROOT, env=ENV)
    return proc, proc.stdout + proc.stderr, storage


def test_the_smoke_run_prints_no_warning_and_no_notice(first_run):
    proc, out, _ = first_run
    assert proc.returncode == 0, out[-3000:]
    for marker in ("Warning", "WARN", "DeprecationWarning", "deprecated", "new API stack",
                   "gputil", "INFO", "/tmp/ray/session_", "To visualize your results"):
        assert marker not in out, f"{marker!r} in the output:\n{out}"


def test_the_smoke_run_prints_the_table_the_iterations_and_where_the_run_is(first_run):
    proc, out, storage = first_run
    lines = [line for line in out.splitlines() if line.strip()]
    exp = storage / "smoke"
    (trial,) = exp.glob("smoke_*")
    table = [i for i, line in enumerate(lines) if "Configuration for experiment" in line]
    iters = [line for line in lines if re.match(r"\[smoke_\w+\] iter +\d/2 +env_steps", line)]
    assert len(table) == 1 and len(iters) == 2, out
    assert re.search(r"iter +1/2 +env_steps +200 .* ETA", iters[0])
    assert re.search(r"iter +2/2 +env_steps +400 .* ETA 0s$", iters[1])
    assert lines[-2:] == [f"done: {trial}  ({trial / 'checkpoint_000000'})",
                          f"TensorBoard: tensorboard --logdir {exp}"]
    # Nothing but Tune's experiment table (7 lines, then where its results are), the
    # iteration lines and the two closing lines.
    assert lines[table[0] + 6] == f"View detailed results here: {exp}"
    assert len(lines) == 1 + 6 + 1 + 2 + 2, out


def test_verbose_brings_the_silenced_notices_back(first_run):
    _, _, storage = first_run
    outs = {}
    for flags in ([], ["-v"]):
        proc = run([sys.executable, "-m", "rllib_cohet.cli", "export", str(storage / "smoke"),
                    "--agent", "agent_0", "--out", str(storage / "agent_0.pt"), *flags],
                   cwd=ROOT, env=ENV)
        assert proc.returncode == 0, proc.stderr[-3000:]
        outs[tuple(flags)] = proc.stdout + proc.stderr
    assert RLMODULE_CONFIG not in outs[()]
    assert RLMODULE_CONFIG in outs[("-v",)]
    assert outs[()].strip().splitlines() == [outs[()].strip()]  # one line: what was written


class Records(logging.Handler):
    """Keeps the messages a logger lets through."""

    def __init__(self) -> None:
        super().__init__()
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@pytest.fixture
def ray_records():
    import ray  # noqa: F401  (Ray sets its loggers' levels on import)

    records = Records()
    logging.getLogger("ray").addHandler(records)
    yield records
    logging.getLogger("ray").removeHandler(records)


def _log_notices() -> None:
    logging.getLogger("ray.tune.utils.util").warning("Install gputil for GPU system monitoring.")
    logging.getLogger("ray._common.deprecation").warning(f"DeprecationWarning: {RLMODULE_CONFIG}")
    logging.getLogger("ray._common.deprecation").warning("DeprecationWarning: `x` has been "
                                                         "deprecated. Use `y` instead.")
    logging.getLogger("ray.tune.tune").info("Wrote the latest version of all result files")
    logging.getLogger("ray.tune.tune").error("Trial task failed for trial smoke_0")
    logging.getLogger("ray.tune.execution").warning("No trial is running and no new trial "
                                                    "can be scheduled (resources)")


def test_quiet_drops_only_the_listed_notices_and_info_and_undoes_it(ray_records):
    with quiet.quiet_notices(0):
        _log_notices()
    inside, ray_records.messages[:] = list(ray_records.messages), []
    # A failed trial, a resource warning and any other deprecation still print.
    assert inside == ["DeprecationWarning: `x` has been deprecated. Use `y` instead.",
                      "Trial task failed for trial smoke_0",
                      "No trial is running and no new trial can be scheduled (resources)"]
    _log_notices()  # outside, and with -v: all of them
    assert len(ray_records.messages) == 6
    ray_records.messages[:] = []
    with quiet.quiet_notices(1):
        _log_notices()
    assert len(ray_records.messages) == 6


def test_ray_init_kwargs_make_a_local_ray_quiet_in_its_workers_only_inside():
    assert quiet.ray_init_kwargs(local=True) == {}
    with quiet.quiet_notices(0):
        assert quiet.ray_init_kwargs(local=True) == {
            "logging_level": logging.WARNING,
            "runtime_env": {"worker_process_setup_hook": "rllib_cohet.quiet.quiet_worker"}}
        assert quiet.ray_init_kwargs(local=False) == {"logging_level": logging.WARNING}
    assert quiet.ray_init_kwargs(local=True) == {}
    with quiet.quiet_notices(2):
        assert quiet.ray_init_kwargs(local=True) == {}
