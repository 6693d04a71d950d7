"""The paper's campaign (CoHet, AAMAS 2025, section 5) as a tool: ``rllib reproduce``.

What it runs, in this order per scenario (``--scenarios``, in the order given):

1. **Table 1**: IPPO, HetGPPO, CoHet_team, CoHet_self on seeds 0 .. ``--seeds`` - 1 (seed by
   seed, so a campaign cut off has even cells), CoHet at the profile's own beta (reference:
   the authors', 20 in percent mode; reverse transport 100, plain);
2. **beta search** (``tune_experiments/beta_search.py``, a Ray Tune grid): CoHet_team and
   CoHet_self, ``intrinsic.beta_mode: percent`` over ``--search-percent`` (5 20 50) and
   ``plain`` over ``--search-plain`` (0.1 1), on seeds ``--search-seeds`` (100 101, not
   the reported ones), ``--search-steps`` env steps per trial. One job per (mode, beta),
   its seeds one after another. The pick per scenario and variant is the (beta, mode) with
   the best mean final agent return, once every beta has its rows;
3. **Table 1 at the searched beta**: CoHet again, same seeds, where the search picked
   another (beta, mode) than the authors'.

and at the end **Table 3**: CoHet_team on navigation with ``--table3-agents`` agents,
``--table3-seeds`` seeds.

Every run is one ``rllib train -f configs/reference/<scenario>_<variant>.yaml`` in a
subprocess (``--profile project``: ``configs/``), one seed each, with ``--set`` overrides for
the budget: ``config.train_batch_size_per_learner=--batch`` and
``runner.num_envs_per_env_runner=--envs`` (6000 and 30: one whole 200-step episode per
sub-env per iteration, as the authors' 60000 over 300). The minibatch (4096) and the epochs
(40 or 45) stay the profile's, so every env step gets the authors' epochs and the authors'
number of gradient steps (epochs / minibatch); what changes is that the policy is updated
10x as often, on 10x smaller batches.

Resumable, from committed files: each finished run appends its row to ``--docs``/table1.csv
(table3.csv, beta_search.csv) and writes ``curves/<key>.csv``; a run with a row is done. A
run cut off mid-way continues from its last checkpoint with ``rllib train --resume`` when
its Tune folder under ``--results`` is still there. ``--commit-records`` commits ``--docs``
each time a job has written its rows and when a sweep stops.

Held-out evaluation (``--eval-interval``, default every 10 iterations, ``--eval-episodes``
32): each Table-1 and Table-3 run writes marl-eval's file, kept as ``--docs``/marl_eval/
<key>.json; the report joins Table 1's into ``--docs``/marl_eval.json and adds rliable
aggregates to docs/results.md.

Modules, each importing only those above it: :mod:`constants`, :mod:`paper`,
:mod:`profiles`, :mod:`options`, :mod:`job`, :mod:`git`, :mod:`sweep_log`,
:mod:`statistics`, :mod:`marl_eval`, :mod:`records`, :mod:`plan`, :mod:`versions`,
:mod:`schedule`, :mod:`launch`, :mod:`forget`, :mod:`sweep`, :mod:`figures`,
:mod:`rliable_section`, :mod:`report`, :mod:`cli`.

Profiles and their versions (:mod:`profiles`): every row says which version produced it
(``reference-v2``, ``reference-v1``, ``project``), a job is done by a row of its own version
(v2's keys end in ``_v2``), and the default profile, ``reference`` (v2), plans what v2
changes, carrying over the v1 rows of the cells whose files build the same in both.
"""
