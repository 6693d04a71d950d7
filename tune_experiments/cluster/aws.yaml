# Ray cluster launcher config for AWS: a CPU head node plus up to 4 CPU workers on demand.
# Run from the repository root (file_mounts copies this checkout to every node):
#   ray up tune_experiments/cluster/aws.yaml
#   ray submit tune_experiments/cluster/aws.yaml tune_experiments/beta_search.py -- \
#       --ray-address auto --config configs/sampling_team.yaml --seeds 4 --iterations 1000
#   ray down tune_experiments/cluster/aws.yaml
# Credentials come from your own AWS setup (environment or ~/.aws), never from this file.
# Ray on your machine must be the version this project pins (2.61), as on the nodes.
cluster_name: rllib-cohet
max_workers: 4
idle_timeout_minutes: 10

provider:
  type: aws
  region: us-west-2
  availability_zone: us-west-2a,us-west-2b
  cache_stopped_nodes: false   # our choice: `ray down` terminates, nothing keeps billing

auth:
  ssh_user: ubuntu             # Ray creates and uses its own key pair when none is given

available_node_types:
  head:
    # Tune's driver, the trials' learners (1 CPU each with num_env_runners: 0).
    resources: {CPU: 8}
    node_config:
      InstanceType: m5.2xlarge
      BlockDeviceMappings:
        - DeviceName: /dev/sda1
          Ebs: {VolumeSize: 100}
  cpu_worker:
    min_workers: 0
    max_workers: 4
    resources: {CPU: 16}
    node_config:
      InstanceType: c5.4xlarge
      InstanceMarketOptions: {MarketType: spot}
  # For the paper's full budget on GPUs (--set runner.num_gpus_per_learner=1 and
  # --set environment.device=cuda), add a node type such as:
  #   gpu_worker: {min_workers: 0, max_workers: 2, resources: {CPU: 8, GPU: 1},
  #                node_config: {InstanceType: g5.2xlarge}}

head_node_type: head

file_mounts:
  "~/rllib-cohet": "."
rsync_exclude: [".venv", ".git", "results", "__pycache__", "*.egg-info"]

setup_commands:
  - python3 -m pip install --upgrade pip
  - python3 -m pip install -e ~/rllib-cohet

head_start_ray_commands:
  - ray stop
  # The dashboard (and `ray job submit`'s API) listens on the head's loopback only:
  # reach it through `ray dashboard tune_experiments/cluster/aws.yaml` (an SSH tunnel).
  - >-
    ulimit -n 65536; OMP_NUM_THREADS=1 ray start --head --port=6379 --object-manager-port=8076
    --autoscaling-config=~/ray_bootstrap_config.yaml --dashboard-host=127.0.0.1

worker_start_ray_commands:
  - ray stop
  - ulimit -n 65536; OMP_NUM_THREADS=1 ray start --address=$RAY_HEAD_IP:6379 --object-manager-port=8076
