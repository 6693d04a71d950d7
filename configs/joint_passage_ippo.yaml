# VMAS joint passage: two linked agents pass a narrow gap in a wall.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set cohet.variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
joint_passage_ippo:
  base: base/defaults.yaml
  env: joint_passage
  cohet:
    variant: ippo
