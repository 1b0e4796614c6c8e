#!/usr/bin/env bash
# scripts/bench.sh - every benchmark, twice: a native timing run, then a
# callgrind run whose instruction counts repeat whatever the load
# (docs/benchmarks.md). Writes one JSON per benchmark and run into
# OUT/timing/ and OUT/callgrind/, and OUT/summary.md (both runs side by side).
#
#   scripts/bench.sh [--out DIR] [--build DIR] [--skip LIST] [--only LIST]
#                    [--no-timing] [--no-callgrind] [--quick] [--keep-dumps] [--no-build]
#                    [--qp-instances N]
#   scripts/bench.sh --compare DIR1 DIR2 [--threshold PCT]
#
# LIST: comma-separated among dynamics, control, system_queries, qp, paths, meshes
# (--skip qp,control leaves out the two slow ones). --qp-instances N: the
# timing run of bench_qp with N instances per size (Ipopt on N/10) instead of
# 200 (a full run takes minutes on an idle machine). --quick runs the timing
# pass in each benchmark's quick mode (a smoke test, not figures).
# --compare prints, for two earlier OUT folders, the callgrind instructions
# per operation of every figure in both and their relative difference, and
# exits 1 if any differs by more than PCT percent (default 1).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

out=""
build="$here/build"
skip=""
only=""
timing=1
callgrind=1
quick=0
keep_dumps=0
do_build=1
compare=()
threshold=1
qp_instances=""

usage() { sed -n '2,19p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --skip) skip=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --no-timing) timing=0; shift ;;
    --no-callgrind) callgrind=0; shift ;;
    --quick) quick=1; shift ;;
    --keep-dumps) keep_dumps=1; shift ;;
    --no-build) do_build=0; shift ;;
    --compare) compare=("$2" "$3"); shift 3 ;;
    --threshold) threshold=$2; shift 2 ;;
    --qp-instances) qp_instances=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "bench.sh: error: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

need=()
command -v jq >/dev/null || need+=(jq)
if [ ${#compare[@]} -eq 0 ] && [ $callgrind -eq 1 ]; then
  command -v valgrind >/dev/null || need+=(valgrind)
fi
if [ ${#need[@]} -gt 0 ]; then
  echo "bench.sh: installing ${need[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

# --compare: callgrind instructions per operation of two runs, figure by figure
if [ ${#compare[@]} -eq 2 ]; then
  a=${compare[0]}/callgrind b=${compare[1]}/callgrind
  [ -d "$a" ] && [ -d "$b" ] || { echo "bench.sh: error: no callgrind/ folder in '${compare[0]}' or '${compare[1]}'" >&2; exit 2; }
  echo "| benchmark | figure | per | run 1 (instructions/op) | run 2 | relative difference |"
  echo "|---|---|---|---:|---:|---:|"
  worst=0
  for f in "$a"/*.json; do
    name=$(basename "$f")
    [ -f "$b/$name" ] || { echo "bench.sh: error: $b/$name missing" >&2; exit 2; }
    rows=$(jq -r -n --slurpfile x "$f" --slurpfile y "$b/$name" '
      ($y[0].figures | map({key: .name, value: .callgrind_instructions_per_op}) | from_entries) as $m
      | $x[0].figures[] | select(.callgrind_instructions_per_op != null and $m[.name] != null)
      | [$x[0].benchmark, .name, .per, .callgrind_instructions_per_op, $m[.name],
         (if .callgrind_instructions_per_op == 0 then 0
          else (($m[.name] - .callgrind_instructions_per_op) / .callgrind_instructions_per_op) end)]
      | @tsv')
    while IFS=$'\t' read -r bench fig per v1 v2 rel; do
      [ -n "$bench" ] || continue
      printf '| %s | %s | %s | %.2f | %.2f | %+.4f%% |\n' "$bench" "$fig" "$per" "$v1" "$v2" \
        "$(awk -v r="$rel" 'BEGIN { printf "%.6f", r * 100 }')"
      worst=$(awk -v w="$worst" -v r="$rel" 'BEGIN { r = r < 0 ? -r : r; print (r * 100 > w ? r * 100 : w) }')
    done <<< "$rows"
  done
  echo
  echo "largest relative difference: ${worst}% (threshold ${threshold}%)"
  awk -v w="$worst" -v t="$threshold" 'BEGIN { exit !(w <= t) }'
  exit $?
fi

out=${out:-$build/bench}
all=(dynamics control system_queries qp paths meshes)
selected=()
for bch in "${all[@]}"; do
  if [ -n "$only" ] && [[ ",$only," != *",$bch,"* ]]; then continue; fi
  if [[ ",$skip," == *",$bch,"* ]]; then continue; fi
  selected+=("$bch")
done
[ ${#selected[@]} -gt 0 ] || { echo "bench.sh: error: no benchmark selected" >&2; exit 2; }

if [ $do_build -eq 1 ]; then
  [ -f "$build/CMakeCache.txt" ] || cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  targets=()
  for bch in "${selected[@]}"; do targets+=("bench_$bch"); done
  cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
fi
commit=$(git -C "$here" rev-parse HEAD 2>/dev/null || true)


# run_one MODE BENCH: runs build/bench_BENCH, its JSON to OUT/MODE/bench_BENCH.json
run_one() {
  local mode=$1 bch=$2 dir="$out/$1" exe="$build/bench_$2"
  local args=(--out "$dir") pre=()
  [ "$bch" = qp ] && args=(--out "$dir/qp")
  if [ "$mode" = callgrind ]; then
    local dumps="$dir/dumps"
    mkdir -p "$dumps"
    args+=(--callgrind)
    pre=(env TLBF_CALLGRIND_DIR="$dumps" valgrind --tool=callgrind --collect-atstart=no
         --callgrind-out-file="$dumps/callgrind.out.%p" --log-file="$dir/bench_$bch.valgrind.log")
  elif [ $quick -eq 1 ]; then
    args+=(--quick)
  elif [ "$bch" = qp ] && [ -n "$qp_instances" ]; then
    args+=(--instances "$qp_instances" --ipopt-instances $(( qp_instances / 10 > 0 ? qp_instances / 10 : 1 )))
  fi
  echo "== $mode: bench_$bch"
  local t0=$SECONDS
  "${pre[@]}" "$exe" "${args[@]}" > "$dir/bench_$bch.txt" 2>&1 || {
    echo "bench.sh: error: bench_$bch ($mode) failed, see $dir/bench_$bch.txt" >&2; return 1; }
  [ "$bch" = qp ] && mv "$dir/qp/bench_qp.json" "$dir/bench_qp.json"
  echo "   $((SECONDS - t0)) s, $dir/bench_$bch.json"
}

modes=()
[ $timing -eq 1 ] && modes+=(timing)
[ $callgrind -eq 1 ] && modes+=(callgrind)
for mode in "${modes[@]}"; do
  mkdir -p "$out/$mode"
  for bch in "${selected[@]}"; do run_one "$mode" "$bch"; done
  if [ "$mode" = callgrind ] && [ $keep_dumps -eq 0 ]; then rm -rf "$out/callgrind/dumps"; fi
done

# summary.md: every figure, timing and callgrind runs side by side
summary="$out/summary.md"
{
  echo "# tlbf benchmarks"
  echo
  echo "Commit ${commit:-unknown}. Ratios and instruction counts are the figures that carry over"
  echo "to another machine; times are records of this one (docs/benchmarks.md)."
  for bch in "${selected[@]}"; do
    t="$out/timing/bench_$bch.json" c="$out/callgrind/bench_$bch.json"
    [ -f "$t" ] || t=/dev/null
    [ -f "$c" ] || c=/dev/null
    echo
    echo "## bench_$bch"
    echo
    jq -r -n --slurpfile t "$t" --slurpfile c "$c" '
      def rec($r): if $r then "measured on \($r.cpu_model), \($r.cores) cores, \($r.date), load \($r.load_average_start[0]) -> \($r.load_average_end[0]), \($r.build_type), \($r.mode) run" else "not run" end;
      "timing: " + rec($t[0]) + "; perf counters: " + (($t[0].perf_counters) // "-") + "  ",
      "callgrind: " + rec($c[0])'
    echo
    echo "| figure | per | median us | p95 us | peer | time ratio | perf instr/op | perf ratio | callgrind instr/op | callgrind ratio |"
    echo "|---|---|---:|---:|---|---:|---:|---:|---:|---:|"
    jq -r -n --slurpfile t "$t" --slurpfile c "$c" '
      def f($v; $p): if $v == null then "-" else ($v * $p | round / $p | tostring) end;
      (($c[0].figures // []) | map({key: .name, value: .}) | from_entries) as $cg
      | (($t[0].figures // []) | map(.name)) as $tn
      | ((($t[0].figures // []) + (($c[0].figures // []) | map(select(.name as $n | $tn | index($n) | not)))))[]
      | . as $x | ($cg[$x.name] // {}) as $y
      | "| \($x.name) | \($x.per) | " + (if ($t[0].figures // [] | map(.name) | index($x.name)) then
          "\(f($x.median_us; 1000)) | \(f($x.p95_us; 1000)) | \($x.peer // "-") | \(f($x.time_ratio; 1000)) | \(f($x.perf_instructions_per_op; 1)) | \(f($x.perf_instruction_ratio; 1000))"
          else "- | - | \($x.peer // "-") | - | - | -" end)
        + " | \(f($y.callgrind_instructions_per_op; 1)) | \(f($y.callgrind_instruction_ratio; 1000)) |"'
  done
} > "$summary"
echo "summary: $summary"
