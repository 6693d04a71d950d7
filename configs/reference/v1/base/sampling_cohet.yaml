# Reference profile v1, sampling, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: sampling.yaml

policy:
  comm_radius: 0.5  # authors' late sampling script (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 20  # authors' late sampling script
  # percent: beta r_int scaled to at most 20% of the agent's largest |r_ext|
  beta_mode: percent  # authors' late sampling script
  dynamics_loss_dims: null  # authors' late sampling script: every observation dim
