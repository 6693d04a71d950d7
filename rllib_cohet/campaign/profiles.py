"""The campaign's profiles and their versions: what a job runs, the version its rows carry,
its key, and which rows of an older version stand for its own.

A profile (``--profile``) is a folder of experiment files. Each row a run writes says which
version of which profile produced it (the CSVs' ``profile`` column: ``reference-v2``,
``reference-v1``, ``project``); rows written before the column existed are the first
campaign's, ``reference-v1`` (:data:`UNLABELLED`). A job is done when a row of *its* version
has its key; so that a job's Tune folder and curve (``<kind>/<key>``, ``curves/<key>.csv``)
never meet another version's, v2 keys end in ``_v2`` (v1's and the project's keep the keys
they always had; ``/`` would make a folder).

**Carried over.** Where an older version's experiment file builds exactly the same
``PPOConfig`` as this version's (``tests/test_campaign.py`` builds both and compares every
key, and trains one tiny iteration of each on one seed), that version's rows stand for this
one's: a job of such a cell is done by a *clean* row (its commit not ``-dirty``) of the
older version with the job's key before the suffix and its budget (iterations, env steps).
Profile v2 changes nothing that HetGPPO and IPPO run in navigation, flocking and
sampling, so those 24 runs carry over from v1; the ``-dirty`` ones among them run again.
"""

from __future__ import annotations

from dataclasses import dataclass

from rllib_cohet.campaign.constants import SCENARIOS, VARIANTS
from rllib_cohet.settings import ExperimentError

#: The version of a row written before the ``profile`` column existed (every row of the
#: campaign of 2026-12, Table 1, Table 3 and the beta search: profile v1).
UNLABELLED = "reference-v1"


@dataclass(frozen=True)
class Profile:
    """One ``--profile``: its experiment files, its rows' version, its jobs' keys and the
    defaults of what it runs.

    Attributes:
        name: the ``--profile`` value.
        folder: its experiment files, ``<folder>/<scenario>_<suffix>.yaml``.
        version: what its rows' ``profile`` column says.
        key_suffix: appended to every job key (none: the keys of before).
        scenarios: the default ``--scenarios``, in the order run.
        search_steps: the default ``--search-steps`` (0: no beta search).
        table3_steps: the default ``--table3-steps`` (0: no Table 3).
        carried_from: the version whose clean rows stand for this one's in ``carried``.
        carried: (scenario, variant) cells whose experiment files build the same
            ``PPOConfig`` in ``carried_from`` as here.
        results: the default ``--results`` folder, under the checkout's ``results/``.
    """

    name: str
    folder: str
    version: str
    results: str
    key_suffix: str = ""
    scenarios: tuple[str, ...] = SCENARIOS
    search_steps: int = 60000
    table3_steps: int = 204000
    carried_from: str = ""
    carried: frozenset[tuple[str, str]] = frozenset()

    def key(self, base: str) -> str:
        """The job key of ``base`` (``sampling_ippo_s0``) in this profile."""
        return base + self.key_suffix

    def base_key(self, key: str) -> str:
        """``key`` without this profile's suffix."""
        return key.removesuffix(self.key_suffix) if self.key_suffix else key

    def config(self, scenario: str, variant: str) -> str:
        """The experiment file of ``scenario`` and ``variant``, relative to the checkout."""
        return f"{self.folder}/{scenario}_{VARIANTS[variant]}.yaml"


#: The ``--profile`` values.
PROFILES: dict[str, Profile] = {p.name: p for p in (
    Profile("reference", "configs/reference", "reference-v2", "reproduce_reference_v2",
            key_suffix="_v2",
            # what v2 changes, most changed first; no beta search, no Table 3
            scenarios=("reverse_transport", "joint_passage", "simple_spread", "navigation",
                       "flocking", "sampling"),
            search_steps=0, table3_steps=0, carried_from="reference-v1",
            carried=frozenset((s, v) for s in ("navigation", "flocking", "sampling")
                              for v in ("ippo", "hetgppo"))),
    Profile("reference_v1", "configs/reference/v1", "reference-v1", "reproduce_reference"),
    Profile("project", "configs", "project", "reproduce_project"),
)}


def profile(name: str) -> Profile:
    """The profile ``--profile name``.

    Raises:
        ExperimentError: no such profile (names the ones there are).
    """
    try:
        return PROFILES[name]
    except KeyError:
        raise ExperimentError(f"profile {name!r}: not a profile; use one of "
                              f"{', '.join(sorted(PROFILES))}") from None

