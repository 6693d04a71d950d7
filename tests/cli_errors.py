"""The CLI in-process on a bad input: exit 2 before Ray starts, one error line."""

from __future__ import annotations

import pytest

import rllib_cohet.ray_start
from rllib_cohet import cli


def forbid_ray(monkeypatch: pytest.MonkeyPatch) -> None:
    """Makes any start of Ray (``rllib_cohet.ray_start.init_ray``) fail the test."""

    def ray_must_not_start(*args, **kwargs):
        raise AssertionError("Ray was started for a bad input")

    monkeypatch.setattr(rllib_cohet.ray_start, "init_ray", ray_must_not_start)


def run_bad(argv: list[str], capsys: pytest.CaptureFixture,
            monkeypatch: pytest.MonkeyPatch) -> str:
    """Runs ``rllib argv`` in-process; asserts exit 2 before Ray and a one-line error without
    a traceback; returns that line."""
    forbid_ray(monkeypatch)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    assert err[-1].startswith("rllib: error: ")
    return err[-1]
