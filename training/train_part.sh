#!/usr/bin/env bash
# One toy event-level ParT: training/train_part.sh SEED [train_part.py options, e.g. --minutes 60]
#   continues models/part_toy_seed$SEED.ckpt.pt (or starts it), appends to
#   models/part_toy_seed$SEED.log.jsonl and exports models/part_toy_seed$SEED.onnx.
# Needs the tensors of training/make_part_data.sh + training/part_tensors.py in $DATA
# (default /tmp/hh4b-train/part3). Lowest priority, one torch thread unless --threads N.
set -euo pipefail
SEED=${1:?usage: train_part.sh SEED [options]}
shift
HERE=$(cd "$(dirname "$0")" && pwd)
PY=${PY:-$HERE/../.venv/bin/python}
DATA=${DATA:-/tmp/hh4b-train/part3}
exec nice -n 19 "$PY" "$HERE/train_part.py" --seed "$SEED" --data "$DATA" "$@"
