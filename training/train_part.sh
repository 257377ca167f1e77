#!/usr/bin/env bash
# One toy event-level ParT: training/train_part.sh SEED [extra train_part.py options]
#   -> models/part_toy_seed$SEED.onnx (and /tmp/hh4b-train/part_seed$SEED/metrics.json)
# Needs the data of training/make_part_data.sh in $DATA (default /tmp/hh4b-train/part).
# One thread, lowest priority: about 15 minutes on the 2-core development VM.
set -euo pipefail
SEED=${1:?usage: train_part.sh SEED}
shift
HERE=$(cd "$(dirname "$0")" && pwd)
PY=${PY:-$HERE/../.venv/bin/python}
DATA=${DATA:-/tmp/hh4b-train/part}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
exec nice -n 19 "$PY" "$HERE/train_part.py" --seed "$SEED" --data "$DATA" \
    --work "/tmp/hh4b-train/part_seed$SEED" --out "$HERE/../models/part_toy_seed$SEED.onnx" "$@"
