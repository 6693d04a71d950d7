"""The user's folder (the current working directory) on ``sys.path``, one way everywhere.

A user's own scenario (``env: my_tasks:MyScenario``) and callbacks
(``runner.callbacks: my_callbacks.MyCallbacks``) may live next to where ``rllib train`` runs.
:func:`put_user_folder_on_path` makes that folder importable: the absolute path, appended
when missing (last, so a file there never shadows an installed package; an ``""`` entry is
not enough, since Ray's workers get the driver's ``sys.path`` but run in other folders).
Pure Python: experiment files are checked with it before Ray is imported.
"""

from __future__ import annotations

import os
import sys


def put_user_folder_on_path() -> str:
    """Appends the current folder (absolute) to ``sys.path`` unless it is there; returns it."""
    folder = os.getcwd()
    if folder not in sys.path:
        sys.path.append(folder)
    return folder
