# VMAS joint passage: two linked agents pass a narrow gap in a wall.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
joint_passage_team:
  base: base/defaults.yaml
  env: joint_passage
  variant: cohet_team
