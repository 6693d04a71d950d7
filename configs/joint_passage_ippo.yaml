# VMAS joint passage: two linked agents pass a narrow gap in a wall.
# IPPO (independent per-agent MLP policies, no communication): the paper's second baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
joint_passage_ippo:
  base: base/defaults.yaml
  env: joint_passage
  cohet:
    variant: ippo
