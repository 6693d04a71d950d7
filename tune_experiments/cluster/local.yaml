# Ray cluster launcher config for your own machines (the "local" / on-prem provider).
# Replace head_ip and worker_ips with your machines' addresses; every machine must accept
# SSH as ssh_user with ssh_private_key, and have python3 with pip. Run from the repository
# root (file_mounts copies this checkout to every node):
#   ray up tune_experiments/cluster/local.yaml
#   ray submit tune_experiments/cluster/local.yaml tune_experiments/beta_search.py -- \
#       --ray-address auto --config configs/sampling_team.yaml --seeds 4 --iterations 200
#   ray down tune_experiments/cluster/local.yaml
cluster_name: rllib-cohet-onprem

provider:
  type: local
  head_ip: 192.168.0.10             # replace: your head machine
  worker_ips: [192.168.0.11, 192.168.0.12]  # replace: your workers (may be empty)

auth:
  ssh_user: ubuntu                  # replace: the account on your machines
  ssh_private_key: ~/.ssh/id_ed25519  # a path to your key; the key never goes in this file

file_mounts:
  "~/rllib-cohet": "."
rsync_exclude: [".venv", ".git", "results", "__pycache__", "*.egg-info"]

setup_commands:
  - python3 -m venv ~/rllib-cohet-venv
  - ~/rllib-cohet-venv/bin/pip install -e ~/rllib-cohet
  # The venv first on PATH in every shell Ray opens on a node: `ray submit` / `ray exec` run
  # `bash --login -i` with ~/.bashrc, so their `python` (and `ray`) are then the venv's. The
  # line goes at the top of ~/.bashrc (before any "not interactive: return" guard), once.
  - >-
    grep -qs 'rllib-cohet-venv/bin' ~/.bashrc ||
    { { echo 'export PATH="$HOME/rllib-cohet-venv/bin:$PATH"  # rllib-cohet';
    cat ~/.bashrc 2>/dev/null || :; } > ~/.bashrc.rllib-cohet && mv ~/.bashrc.rllib-cohet ~/.bashrc; }

head_start_ray_commands:
  - ~/rllib-cohet-venv/bin/ray stop
  # Dashboard and job API on the head's loopback only: reach them with
  # `ray dashboard tune_experiments/cluster/local.yaml` (an SSH tunnel).
  - >-
    OMP_NUM_THREADS=1 ~/rllib-cohet-venv/bin/ray start --head --port=6379
    --autoscaling-config=~/ray_bootstrap_config.yaml --dashboard-host=127.0.0.1

worker_start_ray_commands:
  - ~/rllib-cohet-venv/bin/ray stop
  - OMP_NUM_THREADS=1 ~/rllib-cohet-venv/bin/ray start --address=$RAY_HEAD_IP:6379
