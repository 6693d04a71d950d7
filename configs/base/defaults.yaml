# Shared by every configs/<scenario>_<variant>.yaml (they include it with `base:`).
# It holds only what is not already a default in code: every other setting, its default and
# where the default comes from is a field of rllib_cohet/settings.py (config: PPOSettings,
# e.g. gamma 0.99, lambda 0.9, lr 5e-5; intrinsic: IntrinsicSettings, beta 0.05; policy:
# the communication radius; environment: the episode length, 200 steps; fault_tolerance:
# crashed EnvRunners restarted after 5 s); set any of them in a file's section of that name.
run: PPO

stop:
  # The paper reports results "after 1000 iterations" with a train batch of 60000 env
  # steps. Our batch is 10x smaller (PPOSettings: 6000 steps, minibatch 1000, 10 epochs;
  # sized for a laptop), so 1000 iterations here are 6M env steps. For the paper's batch:
  #   --set config.train_batch_size_per_learner=60000 --set config.minibatch_size=4096
  #   --set config.num_epochs=40
  training_iteration: 1000

checkpoint_config:
  checkpoint_frequency: 50  # our choice: a resumable point every ~5 minutes on 2 cores
  checkpoint_at_end: true
  num_to_keep: 3            # our choice: bounded disk use

runner:
  # The paper used 4 seeds ("4 random environment initializations"):
  # `rllib train -f <file> --num-samples 4` runs seeds 0, 1, 2, 3.
  seed: 0
