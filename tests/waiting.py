"""Waiting for a condition, for tests that must hold on a machine busy with other work.

A test that needs something to happen (a file on disk, a metric in a result, a process
state) polls for exactly that with :func:`wait_for` and goes on as soon as it holds. The
deadline is only there to turn a hang into a failure, so it is sized for a machine at a
third of its quiet speed with room to spare: a fixed sleep or a fixed number of tries is
either too long on a quiet machine or too short on a busy one.

Subprocesses run with :func:`run`: the same generous deadline, the whole process group
(a CLI run's Ray processes included) killed when it passes, and the output's tail in the
failure message.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

#: Seconds before a wait counts as a hang. The slowest condition the suite waits for (a
#: ``rllib train`` subprocess: Ray start, a Tune trial, a few iterations) takes about 40 s on
#: a quiet 2-core machine, so this is 15x that. Override with RLLIB_COHET_TEST_DEADLINE_S.
DEADLINE_S = float(os.environ.get("RLLIB_COHET_TEST_DEADLINE_S", "600"))


def wait_for(
    condition: Callable[[], T | None],
    what: str,
    *,
    timeout_s: float = DEADLINE_S,
    poll_s: float = 0.5,
    alive: Callable[[], bool] | None = None,
) -> T:
    """Calls ``condition()`` until it returns a truthy value, and returns that value.

    Args:
        condition: Checks the state once; falsy means "not yet".
        what: The awaited state, for the failure message ("3 iterations in progress.csv").
        timeout_s: Deadline in seconds.
        poll_s: Pause between two checks (the waiting itself, not a guess of how long).
        alive: Optional check of the thing that should produce the state (e.g. a process
            still running); once it is ``False`` and the condition does not hold, the wait
            fails at once instead of at the deadline.

    Raises:
        AssertionError: The condition did not hold within ``timeout_s``, or ``alive``
            turned ``False`` first.
    """
    start = time.monotonic()
    while True:
        value = condition()
        if value:
            return value
        waited = time.monotonic() - start
        if alive is not None and not alive():
            value = condition()  # it may have happened just before the end
            if value:
                return value
            raise AssertionError(f"gave up waiting for {what}: it ended after {waited:.0f} s")
        if waited > timeout_s:
            raise AssertionError(f"no {what} within {timeout_s:.0f} s")
        time.sleep(poll_s)


def run(args: list[str] | str, *, timeout_s: float = DEADLINE_S,
        **kwargs) -> subprocess.CompletedProcess:
    """``subprocess.run(args, capture_output=True, text=True)`` in its own process group.

    Returns when the process exits. Past ``timeout_s`` the whole group (a CLI run's Ray
    processes included) is killed and the test fails with the output's last lines.
    ``kwargs`` go to ``subprocess.Popen`` (``cwd``, ``env``, ``shell`` for a string).
    """
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kwargs)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        kill_group(proc)
        command = args if isinstance(args, str) else " ".join(args)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:  # a process outside the group holds the pipes
            out, err = "", ""
        raise AssertionError(
            f"{command[:200]} ... still running after {timeout_s:.0f} s\n"
            f"stdout: ...{out[-2000:]}\nstderr: ...{err[-2000:]}"
        ) from None
    return subprocess.CompletedProcess(args, proc.returncode, out, err)


def kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL to ``proc``'s process group (it must have been started in a new session)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()
