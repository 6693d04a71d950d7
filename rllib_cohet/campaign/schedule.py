"""The campaign's time limit: how long a job should take, and which pending job still fits.

``rllib reproduce --time-limit 2h40m`` starts a job only when it is expected to end before the
limit, so that a session that ends (and a machine that is given back with it, taking the
Tune folders and their checkpoints along) cuts off as little training as possible. The
estimate comes from the committed rows alone:

    seconds(job) = STARTUP_S + iterations(job) * trials(job) * rate

(:func:`job_seconds` passes a resumed job's iterations after its checkpoints)

where ``rate`` is the median of ``wall_s / iterations`` over the latest :data:`RECENT` rows
that tell most about the job, tried in this order:

1. its scenario and variant with its number of agents;
2. its scenario and variant with another number of agents (Table 3), scaled to its agents;
3. its scenario's other variants of the same cost: HetGPPO, CoHet_team and CoHet_self stand
   for each other (CoHet adds 4-5% to HetGPPO's iteration, README's speed targets), IPPO
   only for itself; scaled to its agents;
4. its variant in the other scenarios, scaled to its agents;
5. its scenario's other variants, as they are;
6. with none of these: the slowest rate of any scenario, so a job nothing is known of
   starts only when there is time for the slowest kind.

A job's agents are its own (Table 3) or those of its scenario's latest Table 1 row. Scaling goes by
``(n / n_row) ** 2`` for the variants that pass messages (their edge networks run on every
pair of agents within the radius, up to ``n (n - 1)`` pairs) and by ``n / n_row`` for IPPO
(one network per agent). This fallback is rough, because how many pairs lie within the
radius depends on the scenario. Measured in the campaign (2026-12-20, two runs sharing the
cores): reverse transport with 8 agents took 21 s per iteration with IPPO and 140-160 s
with HetGPPO; scaled by the square, flocking's 4-agent HetGPPO rows (55 s) say 220 s and
simple spread's 3-agent ones (10-12 s) 75 s. So the first message-passing run of a
scenario is best started early in a session; once it has a row, step 3 prices the others
of the scenario from it. ``trials`` is 1
for a run and betas x seeds for a beta search (its trials run one after another on one
CPU), and ``wall_s`` is Tune's training seconds of the run.
"""

from __future__ import annotations

import re
import statistics
from collections.abc import Sequence

from rllib_cohet.campaign.job import Job
from rllib_cohet.campaign.options import CampaignOptions

#: Seconds a job takes besides its training iterations (Ray's start, building the
#: algorithm, the last checkpoint, the shutdown). Measured on two flocking runs of the
#: campaign (2026-12-20), as the subprocess's wall seconds minus Tune's training seconds:
#: 32 and 33 s. 60 leaves a margin for a loaded machine.
STARTUP_S = 60.0
#: How many of the latest rows an estimate reads (the machine's speed drifts between days).
RECENT = 4

_DURATION = re.compile(r"^(?:(\d+(?:\.\d+)?)h)?(?:(\d+(?:\.\d+)?)m)?(?:(\d+(?:\.\d+)?)s?)?$")


def parse_duration(text: str) -> float:
    """Seconds of ``text``: ``2h40m``, ``95m``, ``1.5h``, ``3600s`` or ``3600``.

    Raises:
        ValueError: ``text`` is none of these, or zero.
    """
    match = _DURATION.match(text.strip())
    if not text.strip() or match is None or not any(match.groups()):
        raise ValueError(f"time limit {text!r}: give hours, minutes and/or seconds, e.g. "
                         f"2h40m, 95m or 3600")
    hours, minutes, seconds = (float(g) if g else 0.0 for g in match.groups())
    total = 3600 * hours + 60 * minutes + seconds
    if total <= 0:
        raise ValueError(f"time limit {text!r}: must be more than 0 seconds")
    return total


def format_duration(seconds: float) -> str:
    """``1h05m``, ``12m30s`` or ``45s``."""
    s = max(0, round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


#: The variant whose agents pass no messages: its cost grows with the agents, not the pairs.
NO_MESSAGES = "ippo"


def agents_scale(variant: str, n_agents: int, n_row: int) -> float:
    """How much slower an iteration of ``variant`` is with ``n_agents`` than with ``n_row``:
    ``n_agents / n_row`` for IPPO, ``(n_agents / n_row) ** 2`` for the message passers."""
    ratio = n_agents / n_row
    return ratio if variant == NO_MESSAGES else ratio * ratio


def _rate(rows: Sequence, n_agents: int | None = None) -> float | None:
    """Median seconds per iteration of the latest :data:`RECENT` of ``rows``; with
    ``n_agents``, each row's rate is scaled to it first (:func:`agents_scale`)."""
    rates = [r.wall_s / r.iterations
             * (agents_scale(r.variant, n_agents, r.n_agents) if n_agents else 1.0)
             for r in rows if r.iterations > 0 and r.wall_s == r.wall_s and r.wall_s > 0]
    return statistics.median(rates[-RECENT:]) if rates else None


def seconds_per_iteration(rows: Sequence, scenario: str, variant: str,
                          n_agents: int | None = None) -> float | None:
    """The rate an estimate uses (see the module's docstring); None with no rows at all.

    ``rows``: RunRecords of table1.csv and table3.csv, in the order they were written.
    ``n_agents``: the job's agents (Table 3); None: those of its scenario's latest Table 1
    row.
    """
    in_scenario = [r for r in rows if r.scenario == scenario]
    table1 = [r for r in in_scenario if r.table == "table1"]
    if n_agents is None and table1:
        n_agents = table1[-1].n_agents
    same = [r for r in in_scenario if r.variant == variant]
    same_cost = [r for r in in_scenario
                 if (r.variant == NO_MESSAGES) == (variant == NO_MESSAGES)]
    elsewhere = [r for r in rows if r.variant == variant and r.scenario != scenario]
    tries = [([r for r in same if r.n_agents == n_agents], None), (same, n_agents),
             (same_cost, n_agents), (elsewhere if n_agents else [], n_agents),
             ([r for r in in_scenario if r.n_agents == n_agents], None)]
    for pick, scale in tries:
        rate = _rate(pick, scale)
        if rate is not None:
            return rate
    known = [_rate([r for r in rows if r.scenario == s]) for s in sorted({r.scenario
                                                                          for r in rows})]
    known = [r for r in known if r is not None]
    return max(known) if known else None


def expected_seconds(rows: Sequence, *, scenario: str, variant: str, iterations: int,
                     trials: int = 1, n_agents: int | None = None) -> float | None:
    """``STARTUP_S + iterations * trials * rate``; None when no row tells a rate."""
    rate = seconds_per_iteration(rows, scenario, variant, n_agents)
    return None if rate is None else STARTUP_S + iterations * trials * rate


def job_seconds(job: Job, options: CampaignOptions, rows: Sequence) -> float | None:
    """The seconds ``job`` is expected to take, from the finished runs' ``rows``
    (:func:`expected_seconds`), less the iterations its checkpoints under ``--results`` hold
    (a resume starts from them: :meth:`Job.iterations_saved`); None when no row tells."""
    left = (job.iterations * job.trials(len(options.search_seeds))
            - job.iterations_saved(options.results, options.checkpoint_freq))
    return expected_seconds(rows, scenario=job.scenario, variant=job.variant,
                            iterations=max(left, 0), n_agents=job.n_agents)
