# VMAS joint passage: two linked agents pass a narrow gap in a wall.
# CoHet_self: r_int = error of the agent's own dynamics model (Eq. 6 with j = i), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
joint_passage_self:
  base: base/defaults.yaml
  env: joint_passage
  variant: cohet_self
