"""ray_init: Ray's node start is retried on its start-up timeout, and only on that; ray_session.

Ray's 30 s registration window cannot be made to pass on demand, so ``ray.init`` is replaced
by a stand-in that raises Ray's own error text; everything else is Ray's.
"""

import pytest

from rllib_cohet import ray_start

TIMEOUT = Exception("The current node timed out during startup. This could happen because "
                    "some of the raylet failed to startup or the GCS has become overloaded.")


def _ray_init_raising(monkeypatch, errors):
    import ray

    calls, shutdowns = [], []

    def init(**kwargs):
        calls.append(kwargs)
        if errors:
            raise errors.pop(0)
        return "context"

    monkeypatch.setattr(ray, "init", init)
    monkeypatch.setattr(ray, "shutdown", lambda: shutdowns.append(1))
    return calls, shutdowns


def test_a_startup_timeout_starts_ray_again(monkeypatch, capsys):
    calls, shutdowns = _ray_init_raising(monkeypatch, [TIMEOUT, TIMEOUT])
    assert ray_start.ray_init(num_cpus=2) == "context"
    assert calls == [{"num_cpus": 2}] * 3 and len(shutdowns) == 2
    err = capsys.readouterr().err
    assert "attempt 2 of 3" in err and "attempt 3 of 3" in err


def test_the_third_timeout_is_raised(monkeypatch):
    calls, _ = _ray_init_raising(monkeypatch, [TIMEOUT] * 3)
    with pytest.raises(Exception, match="timed out during startup"):
        ray_start.ray_init()
    assert len(calls) == 3


def test_any_other_error_is_raised_at_once(monkeypatch):
    calls, shutdowns = _ray_init_raising(monkeypatch, [ValueError("bad num_cpus")])
    with pytest.raises(ValueError, match="bad num_cpus"):
        ray_start.ray_init(num_cpus=-1)
    assert len(calls) == 1 and not shutdowns


def test_ray_session_shuts_down_only_the_ray_it_started(monkeypatch):
    import ray

    calls, shutdowns = _ray_init_raising(monkeypatch, [])
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    with pytest.raises(KeyError), ray_start.ray_session(num_cpus=3) as started:
        assert started
        raise KeyError("the block fails")  # Ray is shut down all the same
    assert calls[0]["address"] == "local" and calls[0]["num_cpus"] == 3
    assert calls[0]["runtime_env"] == {"env_vars": ray_start.THREAD_ENV}
    assert len(shutdowns) == 1
    monkeypatch.setattr(ray, "is_initialized", lambda: True)  # up already: joined, left up
    with ray_start.ray_session() as started:
        assert not started
    assert len(calls) == 1 and len(shutdowns) == 1
