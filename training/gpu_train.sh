#!/usr/bin/env bash
# One stretch of training of the toy ParT seeds on a GPU machine, from the committed
# checkpoints, on fresh events made there; the checkpoints and logs come back in $OUT.
#
#   bash training/gpu_train.sh MINUTES        (from the repository root, with .gpu/ carried:
#                                              training/gpu_prepare.sh made it)
#
# Steps: the kit's wheels into a private site folder; the kit's hh4b binary; fresh training
# events (training/make_part_data.sh, all cores, seeds offset by SEED_OFFSET, default the
# clock; SCALE multiplies the event counts); their tensors (training/part_tensors.py, one
# process per file); then every seed of SEEDS (default "1 2") trained at once on the GPU for
# MINUTES with batches of BATCH (default 256) events; the checkpoints, the logs and this
# script's log copied to $OUT. The recipe and the exported contract are the CPU's
# (training/train_part.py); only the device and the batch size differ, and each log line
# records the device. Export the models afterwards, where the tests run:
#   training/train_part.sh N --stages export
# On a machine without a GPU it runs the same steps on the CPU (how it is tested).
set -euo pipefail
MINUTES=${1:?usage: gpu_train.sh MINUTES}
: "${OUT:?OUT names the folder the checkpoints are copied to}"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
KIT=${KIT:-$ROOT/.gpu}
WORK=${WORK:-/tmp/hh4b-gpu}
PY=${PY:-python3}
SEEDS=${SEEDS:-"1 2"}
BATCH=${BATCH:-256}
SEED_OFFSET=${SEED_OFFSET:-$(date +%s)}
CORES=$(nproc)
mkdir -p "$WORK" "$OUT"
exec > >(tee "$OUT/gpu_train.log") 2>&1
stamp() { echo "[$(date +%H:%M:%S)] $*"; }

stamp "kit $(cat "$KIT/commit" 2>/dev/null || echo '?'), $CORES cores, seeds $SEEDS, $MINUTES min, seed offset $SEED_OFFSET"
if compgen -G "$KIT/whl/*.whl" > /dev/null; then
    "$PY" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
        --target "$WORK/site" "$KIT"/whl/*.whl
    export PYTHONPATH=$WORK/site${PYTHONPATH:+:$PYTHONPATH}
fi
"$PY" -c 'import torch; print("torch", torch.__version__, "cuda:", torch.cuda.is_available() and torch.cuda.get_device_name(0))'
if [ -z "${HH4B:-}" ]; then
    # Python's lzma, not xz: the image is not known to have xz
    "$PY" -c 'import lzma, shutil, sys; shutil.copyfileobj(lzma.open(sys.argv[1]), open(sys.argv[2], "wb"))' \
        "$KIT/hh4b.xz" "$WORK/hh4b"
    chmod +x "$WORK/hh4b"
    HH4B=$WORK/hh4b
fi

stamp "events"
rm -rf "$WORK/data"
HH4B=$HH4B JOBS=$CORES SEED_OFFSET=$SEED_OFFSET SCALE=${SCALE:-1} \
    bash "$ROOT/training/make_part_data.sh" "$WORK/data"
stamp "tensors"
ls "$WORK"/data/*.parquet | xargs -P "$CORES" -n 1 "$PY" "$ROOT/training/part_tensors.py" > /dev/null

stamp "training"
pids=()
for seed in $SEEDS; do
    "$PY" "$ROOT/training/train_part.py" --seed "$seed" --data "$WORK/data" --minutes "$MINUTES" \
        --batch-size "$BATCH" --validate-minutes "$(awk -v m="$MINUTES" 'BEGIN { print m / 3 }')" \
        --stages train > "$WORK/train_$seed.log" 2>&1 &
    pids+=($!)
done
status=0
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
for seed in $SEEDS; do
    tail -n 2 "$WORK/train_$seed.log"
    cp "$ROOT/models/part_toy_seed$seed.ckpt.pt" "$ROOT/models/part_toy_seed$seed.log.jsonl" "$OUT/"
done
stamp "done (status $status): the checkpoints and logs are in $OUT; copy them into models/"
exit $status
