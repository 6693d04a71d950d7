# Reference profile v1, navigation, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: navigation.yaml

policy:
  comm_radius: 0.75  # authors' late navigation script (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 20  # authors' late navigation script
  # percent: beta r_int scaled to at most 20% of the agent's largest |r_ext|
  beta_mode: percent  # authors' late navigation script
  dynamics_loss_dims: [0, 6]  # authors' late navigation script: f_i fits obs dims 0-5 only
