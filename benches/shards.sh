#!/usr/bin/env bash
# The main job on one machine against the same job in N Slurm shards (one core each), on the
# same cores, both in one run: wall times, the merged outputs compared byte for byte with the
# one-machine run's (timing files aside), and each stage's cost per event on one core (from
# the merged TimeReport, every shard having run with --threads 1).
#
#   benches/shards.sh [N_SHARDS] [extra hh4b run args, e.g. -s ...]
# Needs a Slurm that takes jobs here (tools/slurm_local.sh start) and a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-4}; shift || true
HH4B=${HH4B:-target/release/hh4b}
T=$(mktemp -d /tmp/hh4b-shards.XXXX)
tools/slurm_local.sh status || tools/slurm_local.sh start

start=$(date +%s.%N)
"$HH4B" run configs/jetfree.toml --quiet --out "$T/whole" "$@" > "$T/whole.log"
whole=$(echo "$(date +%s.%N) - $start" | bc)

start=$(date +%s.%N)
"$HH4B" submit configs/jetfree.toml --slurm --shards "$N" --cpus-per-task 1 --out "$T/slurm" "$@" > "$T/submit.log"
until "$HH4B" submit --status "$T/slurm" | grep -q "no job of this submission is in Slurm's queue"; do sleep 2; done
sharded=$(echo "$(date +%s.%N) - $start" | bc)
"$HH4B" submit --status "$T/slurm"

same=0; differ=0
while IFS= read -r f; do
  case "$f" in */time_report.json|./report.md) continue ;; esac
  if cmp -s "$T/whole/$f" "$T/slurm/$f"; then same=$((same + 1)); else differ=$((differ + 1)); echo "differs: $f"; fi
done < <(cd "$T/whole" && find . -type f)
diff <(grep -v ' events/s\.' "$T/whole/report.md") <(grep -v ' events/s\.' "$T/slurm/report.md") >/dev/null \
  && echo "report.md: the same but for its timing lines" || { echo "report.md differs"; differ=$((differ + 1)); }
printf 'one machine (threads from the config): %.1f s\n%s Slurm shards of one core, submitted to merged report: %.1f s\n' "$whole" "$N" "$sharded"
echo "files compared: $same the same, $differ different"
python3 - "$T/slurm/infer/time_report.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))
print(f"pass 1 on one core per shard: {t['events']} events, {t['wall_seconds']:.1f} core-seconds summed over shards")
for m in t["modules"]:
    if m["total_seconds"] > 0.05:
        print(f"  {m['label']:12s} {m['type_name']:24s} {m['events']:8d} events  {m['mean_ms']:8.3f} ms/event")
PY
echo "outputs in $T"
