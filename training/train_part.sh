#!/usr/bin/env bash
# One toy event-level ParT: training/train_part.sh SEED [extra train_part.py options]
#   -> models/part_toy_seed$SEED.onnx (and /tmp/hh4b-train/part_seed$SEED/metrics.json)
# Needs the data of training/make_part_data.sh in $DATA (default /tmp/hh4b-train/part).
# Lowest priority, one torch thread unless the options say --threads N.
set -euo pipefail
SEED=${1:?usage: train_part.sh SEED}
shift
HERE=$(cd "$(dirname "$0")" && pwd)
PY=${PY:-$HERE/../.venv/bin/python}
DATA=${DATA:-/tmp/hh4b-train/part}
exec nice -n 19 "$PY" "$HERE/train_part.py" --seed "$SEED" --data "$DATA" \
    --work "/tmp/hh4b-train/part_seed$SEED" --out "$HERE/../models/part_toy_seed$SEED.onnx" "$@"
