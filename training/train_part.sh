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
# Under autogroup scheduling (on by default in most Linux kernels) nice only orders the
# processes of one session: sessions share the cores equally, so a niced training started
# from another shell took two thirds of a 2-core machine from the build beside it. The
# training therefore runs in a session of its own, niced as a group (stop it with kill).
if [[ -z ${HH4B_TRAIN_SESSION:-} ]]; then
    HH4B_TRAIN_SESSION=1 exec setsid --wait "$0" "$SEED" "$@"
fi
echo 19 > /proc/self/autogroup 2>/dev/null || true
exec nice -n 19 "$PY" "$HERE/train_part.py" --seed "$SEED" --data "$DATA" "$@"
