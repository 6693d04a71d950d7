"""The one error type of experiment loading; the CLI prints its message and exits 2.

It is :class:`rllib_cohet.settings.ExperimentError`, defined with the settings it reports on.
"""

from rllib_cohet.settings import ExperimentError

__all__ = ["ExperimentError"]
