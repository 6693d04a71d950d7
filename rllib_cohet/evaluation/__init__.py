"""Evaluation the way the field reports it: marl-eval result files and rliable aggregates.

- :mod:`.marl_eval_layout`: marl-eval's JSON layout (writer, reader, validator);
- :mod:`.aggregates`: IQM, mean, median, optimality gap, probability of improvement and
  performance profiles with stratified bootstrap intervals (``rliable``);
- :mod:`.report`: ``rllib report RESULTS.json... --out DIR`` (PNG plots, CSV, Markdown).
"""
