# Reference profile v1, joint_passage, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: joint_passage.yaml

policy:
  comm_radius: 0.75  # authors' late joint passage script (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 20  # authors' late joint passage script
  # percent: beta r_int scaled to at most 20% of the agent's largest |r_ext|
  beta_mode: percent  # authors' late joint passage script
  dynamics_loss_dims: null  # authors' late joint passage script: every observation dim
