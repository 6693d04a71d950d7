"""Ray, RLlib and Tune notices a user of the ``rllib`` CLI cannot act on, silenced there.

The CLI entry points (``rllib train``, ``evaluate``, ``render``, ``export`` and the beta
search) run inside :func:`quiet_notices`; ``-v`` runs them without it. Importing
``rllib_cohet`` changes no logging: only these entry points ask for it.

What is silenced, and only that:

- INFO lines of the ``ray`` loggers (e.g. ``Started a local Ray instance.``, Tune's ``Wrote
  the latest version of all result files``, ``Checkpoint successfully created at``): the
  CLI prints where the run and its checkpoints are itself. Their WARNING and ERROR lines
  (a failed trial, a resource that cannot be scheduled, an env runner that died) still print.
- The warnings in :data:`NOTICES`, each matched by its logger and its text, none about this
  run: RLlib's note that PPO runs on its new API stack (the stack this plugin is written
  for), RLlib's deprecation of ``RLModuleConfig`` (RLlib's own ``RLModule.__init__`` builds
  one for every module, RLlib's stock modules too) and Tune's advice to install gputil for
  GPU monitoring. Every other deprecation, ours included, still prints.
- Tune's own TensorBoard hint, which points into Ray's session folder
  (``/tmp/ray/session_*/artifacts/...``); the CLI's closing line names the run's folder.

Python ``warnings`` are not filtered. Entering :func:`quiet_notices` imports nothing (a bad
input still fails before Ray is imported); what needs Ray is done by :func:`ray_init_kwargs`,
which ``rllib_cohet.ray_start.init_ray`` calls as it starts Ray. Ray's workers are processes of
their own: a local Ray started inside :func:`quiet_notices` runs :func:`quiet_worker` in each
of them (Ray's ``worker_process_setup_hook``); on a cluster joined with ``--ray-address`` the
workers keep Ray's logging (the cluster's runtime_env is its own), the driver is quiet.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Callable, Iterator
from typing import Any

#: ``(logger name, text of the message)`` of each warning silenced.
NOTICES: tuple[tuple[str, str], ...] = (
    ("ray.rllib.algorithms.algorithm_config", "on the new API stack! This is the new default"),
    ("ray._common.deprecation", "`RLModule(config=[RLModuleConfig object])` has been deprecated"),
    ("ray.tune.utils.util", "Install gputil for GPU system monitoring."),
)
#: The logger whose INFO lines are silenced (its warnings and errors still print).
RAY_LOGGER = "ray"
#: Ray's ``worker_process_setup_hook``: run in each worker process of a quiet local Ray.
WORKER_SETUP_HOOK = f"{__name__}.quiet_worker"

#: Inside :func:`quiet_notices`: what undoes each change made so far; outside: ``None``.
_undo: list[Callable[[], None]] | None = None
#: Whether :func:`ray_init_kwargs` has silenced what needs Ray (once per :func:`quiet_notices`).
_ray_quiet = False


class KnownNotice(logging.Filter):
    """Drops the records of one logger whose message contains one of ``texts``.

    Args:
        texts: Substrings of the messages to drop.
    """

    def __init__(self, texts: tuple[str, ...]) -> None:
        super().__init__()
        self.texts = texts

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        return not any(text in message for text in self.texts)


def _install_filters() -> list[Callable[[], None]]:
    """Adds a :class:`KnownNotice` to each logger of :data:`NOTICES` (a logger made now is the
    one its module gets on import); returns the undos."""
    texts: dict[str, tuple[str, ...]] = {}
    for name, text in NOTICES:
        texts[name] = (*texts.get(name, ()), text)
    undo = []
    for name, wanted in texts.items():
        logger = logging.getLogger(name)
        if not any(isinstance(f, KnownNotice) for f in logger.filters):
            notice = KnownNotice(wanted)
            logger.addFilter(notice)
            undo.append(lambda logger=logger, notice=notice: logger.removeFilter(notice))
    return undo


def _warnings_only(logger: logging.Logger) -> Callable[[], None]:
    """Raises ``logger``'s level to WARNING (no lower level than before); returns the undo."""
    level = logger.level
    if logger.getEffectiveLevel() < logging.WARNING:
        logger.setLevel(logging.WARNING)
    return lambda: logger.setLevel(level)


def quiet_worker() -> None:
    """Ray's ``worker_process_setup_hook``: the same silencing in a worker process, for the
    rest of its life (Ray is imported there and sets no level again)."""
    _install_filters()
    _warnings_only(logging.getLogger(RAY_LOGGER))


def _drop_tune_tensorboard_hint() -> Callable[[], None]:
    """Makes Tune's progress reporter print no TensorBoard hint; returns the undo."""
    from ray.tune.experimental import output

    reporter = output.ProgressReporter
    original = reporter.__dict__.get("experiment_started")
    if original is None:  # another Tune: nothing to patch
        return lambda: None

    def experiment_started(self, *args: Any, tensorboard_path: Any = None, **kwargs: Any):
        return original(self, *args, **kwargs)

    reporter.experiment_started = experiment_started
    return lambda: setattr(reporter, "experiment_started", original)


def ray_init_kwargs(*, local: bool) -> dict[str, Any]:
    """The ``ray.init`` keyword arguments that make the Ray about to start quiet; ``{}``
    outside :func:`quiet_notices`.

    Inside it, also silences what needs Ray imported: the ``ray`` logger's INFO lines and
    Tune's TensorBoard hint (undone as :func:`quiet_notices` exits).

    Args:
        local: A local Ray (its workers get :func:`quiet_worker` as their setup hook); else a
            cluster joined (only the driver is quiet).

    Returns:
        ``logging_level`` (``ray.init`` sets the ``ray`` logger's level to it; INFO by
        default) and, for a local Ray, ``runtime_env`` with the worker setup hook.
    """
    global _ray_quiet
    if _undo is None:
        return {}
    if not _ray_quiet:
        _undo.append(_drop_tune_tensorboard_hint())
        _undo.append(_warnings_only(logging.getLogger(RAY_LOGGER)))
        _ray_quiet = True
    kwargs: dict[str, Any] = {"logging_level": logging.WARNING}
    if local:
        kwargs["runtime_env"] = {"worker_process_setup_hook": WORKER_SETUP_HOOK}
    return kwargs


@contextlib.contextmanager
def quiet_notices(verbose: int | bool = 0) -> Iterator[None]:
    """Silences, while inside, the notices listed in the module docstring.

    Args:
        verbose: The CLI's ``-v`` count; any but 0 silences nothing.
    """
    global _undo, _ray_quiet
    if verbose or _undo is not None:
        yield
        return
    _undo = _install_filters()
    if "ray" in sys.modules:  # imported already: its level is set (else ray_init_kwargs)
        _undo.append(_warnings_only(logging.getLogger(RAY_LOGGER)))
    try:
        yield
    finally:
        undo, _undo, _ray_quiet = _undo, None, False
        for step in reversed(undo):
            step()
