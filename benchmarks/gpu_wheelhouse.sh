#!/usr/bin/env bash
# Builds wheelhouse/: the wheels a Python 3.12 machine with torch, torch-geometric and numpy
# already installed (and no package registry) needs for benchmarks/gpu_check.py's Ray-free tier:
# VMAS and the packages it and our code import that such a machine lacks, and this project as a
# wheel. Run it here (where a registry is reachable), from anywhere in the tree:
#
#   bash benchmarks/gpu_wheelhouse.sh            # PYTHON=... picks the interpreter whose pip runs
#
# On the GPU machine (docs/gpu_check.md), with wheelhouse/ carried along with the tree:
#
#   pip install --no-index --no-deps wheelhouse/*.whl && python benchmarks/gpu_check.py --require-cuda
#
# --no-deps: our package declares ray and an exact torch pin, which that machine cannot (and
# need not) satisfy; each wheel here is installed as it is, nothing else is fetched. Ray's wheel
# alone is larger than what travels with the tree (64 MiB), so the RLlib tier of the check runs
# only where Ray is installed. Every wheel must be pure Python (py3-none-any): the one built here
# installs on any Python 3.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT="$ROOT/wheelhouse"
PYTHON=${PYTHON:-python3}
LIMIT_MIB=64

# The versions the project is tested with (pyproject.toml pins vmas==1.5.2; VMAS 1.5.2 needs
# gym, gym-notices, pyglet<=1.5.27 and six; our envs need gymnasium).
REQUIREMENTS=(
    vmas==1.5.2
    gym==0.26.2
    gym-notices==0.0.8
    pyglet==1.5.27
    six==1.17.0
    cloudpickle==3.1.3
    gymnasium==1.2.2
    farama-notifications==0.0.6
)

rm -rf "$OUT"
mkdir -p "$OUT"
"$PYTHON" -m pip wheel --quiet --no-deps --wheel-dir "$OUT" "${REQUIREMENTS[@]}"
"$PYTHON" -m pip wheel --quiet --no-deps --wheel-dir "$OUT" "$ROOT"

status=0
for wheel in "$OUT"/*.whl; do
    case "$(basename "$wheel")" in
        *-py3-none-any.whl | *-py2.py3-none-any.whl) ;;
        *) echo "gpu_wheelhouse: $(basename "$wheel") is not pure Python" >&2; status=1 ;;
    esac
done

# What travels: the tree (tracked and untracked-but-not-ignored files) and wheelhouse/.
tree_bytes=$(cd "$ROOT" && git ls-files -z --cached --others --exclude-standard \
    | xargs -0 -r stat -c %s -- 2>/dev/null | awk '{s += $1} END {print s + 0}')
wheel_bytes=$(du -cb "$OUT"/*.whl | tail -1 | cut -f1)
total=$((tree_bytes + wheel_bytes))
ls -l "$OUT"
awk -v t="$tree_bytes" -v w="$wheel_bytes" -v s="$total" -v n="$(ls "$OUT"/*.whl | wc -l)" \
    -v lim="$LIMIT_MIB" 'BEGIN {
    m = 1048576
    printf "gpu_wheelhouse: %d wheels, %.2f MiB; tree %.2f MiB; together %.2f MiB of %d MiB\n",
        n, w / m, t / m, s / m, lim
}'
if [ "$total" -gt $((LIMIT_MIB * 1048576)) ]; then
    echo "gpu_wheelhouse: over the ${LIMIT_MIB} MiB that travel with the tree" >&2
    status=1
fi
exit "$status"
