# Reference profile v2, sampling, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: sampling.yaml

policy:
  comm_radius: 0.5  # authors' sampling script 63d7d0f (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 20  # authors' sampling script 63d7d0f
  # percent: beta r_int scaled to at most 20% of the agent's largest |r_ext|
  beta_mode: percent  # authors' sampling script 63d7d0f
  dynamics_loss_dims: null  # authors' scripts from 5e97511 on: f_i fits every observation dim
  # Their f_i took one Adam step per collected 200-step episode (1 per 200 env steps). Here
  # it steps on PPO's minibatches for dynamics_epochs passes over each train batch of B
  # rows: ceil(20 B / 4096) steps, 1 per 204.8 env steps (6000-step batch: 30 steps).
  dynamics_epochs: 20  # our choice, for the authors' rate of dynamics updates
