# Reference profile v1, simple_spread, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: simple_spread.yaml

policy:
  comm_radius: 0.45  # authors' late simple spread script (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 20  # authors' late simple spread script
  # percent: beta r_int scaled to at most 20% of the agent's largest |r_ext|
  beta_mode: percent  # authors' late simple spread script
  dynamics_loss_dims: null  # authors' late simple spread script: every observation dim
