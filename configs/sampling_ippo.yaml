# VMAS sampling: agents with lidars of different ranges collect one-time rewards on a grid.
# IPPO (independent per-agent MLP policies, no communication): the paper's second baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
sampling_ippo:
  base: base/defaults.yaml
  env: sampling
  cohet:
    variant: ippo
