# VMAS joint passage: two linked agents pass a narrow gap in a wall.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
joint_passage_ippo:
  base: base/defaults.yaml
  env: joint_passage
  variant: ippo
