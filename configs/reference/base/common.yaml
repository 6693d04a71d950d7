# The reference profile, version 2: CoHet as its authors last ran each scenario
# (docs/reference_profile.md restates their settings, says what changed from version 1 in
# v1/ and marks what is unclear). Shared by every configs/reference/*.yaml through one base
# per scenario (base/<scenario>.yaml). Each value names its source: "authors' scripts" are
# what every version of the CoHet authors' public training scripts sets (RLlib 2.1,
# VMAS 1.2); a scenario's value names the script's commit (63d7d0f: navigation, flocking,
# sampling, simple spread; 5e97511: joint passage; 652e0bb: reverse transport); "our
# choice" is this project's where they give nothing we can use.
# Their bugs are not copied: r_int enters the rewards before GAE here (on their master
# branch it was added after; their later branch gae-post adds it before, as here).
base: ../../base/defaults.yaml  # stop, checkpoints, seed: the project's defaults (ours)

config:
  lr: 5.0e-5  # authors' scripts (every scenario, 63d7d0f, 5e97511, 652e0bb)
  gamma: 0.99  # authors' scripts
  lambda_: 0.9  # authors' scripts
  clip_param: 0.2  # authors' scripts
  vf_loss_coeff: 1.0  # authors' scripts
  vf_clip_param: .inf  # authors' scripts (no value clipping)
  use_kl_loss: true  # authors' scripts: a KL term with an adaptive coefficient
  kl_coeff: 0.01  # authors' scripts (initial coefficient; flocking: 0, see base/flocking.yaml)
  kl_target: 0.01  # authors' scripts
  grad_clip_by: global_norm  # authors' RLlib clipped the norm (theirs: over all agents at once)
  # The authors' batch. A campaign with a smaller budget overrides it, e.g.
  # --set config.train_batch_size_per_learner=6000 --set runner.num_envs_per_env_runner=30
  train_batch_size_per_learner: 60000  # authors' scripts
  # Keep 4096 when overriding the batch: the CoHet files' dynamics_epochs assumes it.
  minibatch_size: 4096  # authors' scripts
  # 60000 / 300 = 200 steps per sub-env: one whole episode each per iteration, as their
  # batches were made of complete 200-step episodes.
runner:
  num_envs_per_env_runner: 300  # our choice, for whole episodes

environment:
  max_steps: 200  # authors' scripts (200-step episodes; also the project's default)
  heterogeneity: none  # authors' scripts: no agent is made physically different
policy:
  model_config:
    critic: separate  # authors' scripts (every version): a separate GNN and decoder for the value
    node_velocity: true  # authors' code keeps the agent's own velocity in x_i
    edge_distance: true  # authors' code: e_ij = p_j - p_i, |p_j - p_i|, v_j - v_i
