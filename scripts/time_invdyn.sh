#!/usr/bin/env bash
# Time `tlbf invdyn --lowpass 6` (LOWPASS= for none) on arm26 motions of 5k, 20k, 40k and 200k
# rows (scripts/make_motion.py) and print CPU seconds per run and per row,
# as ratios to the 5k run (docs/validation.md). CPU time (user + sys, the
# best of REPEAT runs) rather than wall time, because the machine is shared.
#   scripts/time_invdyn.sh [ROWS...]
#   (env: TLBF=build/tlbf REPEAT=3 DATA=../shared/data LOWPASS=6)
set -euo pipefail
cd "$(dirname "$0")/.."
TLBF=${TLBF:-build/tlbf}
REPEAT=${REPEAT:-3}
DATA=${DATA:-../shared/data}
LOWPASS=${LOWPASS-6}
filter=()
[ -z "$LOWPASS" ] || filter=(--lowpass "$LOWPASS")
MODEL=$DATA/arm26/arm26.osim
ROWS=("$@")
[ ${#ROWS[@]} -gt 0 ] || ROWS=(5000 20000 40000 200000)
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
TIMEFORMAT='%3U %3S'
base=""
printf "%8s %10s %12s %14s %9s\n" rows "cpu s" "us per row" "per-row ratio" "rows out"
for n in "${ROWS[@]}"; do
  python3 scripts/make_motion.py "$n" "$dir/m.mot"
  best=""
  for ((k = 0; k < REPEAT; ++k)); do
    t=$( { time "$TLBF" invdyn "$MODEL" "$dir/m.mot" "${filter[@]}" --out "$dir/o.sto" \
             >/dev/null 2>&1; } 2>&1 | awk '{print $1 + $2}')
    if [ -z "$best" ] || awk -v a="$t" -v b="$best" 'BEGIN{exit !(a < b)}'; then best=$t; fi
  done
  per=$(awk -v t="$best" -v n="$n" 'BEGIN{printf "%.2f", t / n * 1e6}')
  [ -n "$base" ] || base=$per
  out=$(awk 'f{n++} /^endheader/{f=1; getline} END{print n}' "$dir/o.sto")
  printf "%8d %10.3f %12s %14.2f %9d\n" "$n" "$best" "$per" \
    "$(awk -v a="$per" -v b="$base" 'BEGIN{print a / b}')" "$out"
done
