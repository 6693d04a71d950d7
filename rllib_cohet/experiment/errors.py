"""The one error type of experiment loading; the CLI prints its message and exits 2."""

from __future__ import annotations


class ExperimentError(ValueError):
    """A user error in an experiment file or a command-line override.

    The message is the whole report: it names the key (``config.lr``, ``cohet.beta``), says
    what is wrong and what to do, and fits on one line.
    """
