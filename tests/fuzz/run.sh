#!/usr/bin/env bash
# tests/fuzz/run.sh - build the libFuzzer targets of tests/fuzz/ (clang,
# AddressSanitizer + UndefinedBehaviorSanitizer) into build-fuzz and run them.
#
#   tests/fuzz/run.sh [TARGET...]          every target (or the named ones) for
#                                          FUZZ_SECONDS each (default 60)
#   tests/fuzz/run.sh long TARGET [SECS]   one target for SECS (default 3600),
#                                          keeping the grown corpus in
#                                          build-fuzz/grown/TARGET for the next run
#   tests/fuzz/run.sh replay TARGET FILE...  run the target once on each file
#                                          (a reproducer, tests/fuzz/regressions/)
#   tests/fuzz/run.sh build                only build
#
# TARGET is the part after fuzz_: model_json osim scenario table qp_json
# qp_property vtp mesh. Each run starts from a copy of tests/fuzz/corpus/TARGET and
# tests/fuzz/regressions/TARGET (the committed corpus never grows) with
# -timeout=10 -rss_limit_mb=2048 and the target's -max_len and dictionary. Exit status 0 when no target found
# anything; otherwise 1, and the reproducer's path is printed (under
# build-fuzz/findings/). A reproducer replays with
#   build-fuzz/fuzz_TARGET FILE
#
# Environment: FUZZ_SECONDS (60), BUILD_DIR (build-fuzz), TLBF_FUZZ_SKIP
# (checks to switch off, docs/fuzzing.md; unset = the findings still open on
# this branch are skipped, empty = every check on), FUZZ_ARGS (extra
# libFuzzer options).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$here"
mode=run
case "${1:-}" in
  long|replay|build) mode=$1; shift ;;
  -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
esac

all_targets=(model_json osim scenario table qp_json qp_property vtp mesh)

# per-target input size limit and dictionary
max_len_of() {
  case "$1" in
    model_json|osim) echo 16384 ;;
    scenario|qp_json|vtp|mesh) echo 8192 ;;
    table|qp_property) echo 4096 ;;
    *) echo 4096 ;;
  esac
}
dict_of() {
  case "$1" in
    osim) echo tests/data/osim/osim.dict ;;
    *) [ -f "tests/fuzz/dict/$1.dict" ] && echo "tests/fuzz/dict/$1.dict" || true ;;
  esac
}

# --- packages: the build's (as scripts/run.sh) and clang's fuzzer runtime
packages=(build-essential cmake pkg-config g++ libsimbody-dev coinor-libipopt-dev
  libassimp-dev liblapacke-dev libopenblas-dev libgsl-dev libxml2-dev libjansson-dev
  libplplot-dev libcmocka-dev zlib1g-dev clang libclang-rt-14-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "tlbf fuzz: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

build=${BUILD_DIR:-build-fuzz}
CC=clang CXX=clang++ cmake -S . -B "$build" -DTLBF_FUZZ=ON -DTLBF_SANITIZE=ON \
  -DCMAKE_BUILD_TYPE=Debug >/dev/null
cmake --build "$build" -j "$(nproc)" --target fuzz_targets
[ "$mode" = build ] && exit 0

# Every check on but one: the solver findings of docs/fuzzing.md are fixed and
# their reproducers (tests/fuzz/regressions/) replay first; Ipopt still stops
# as "optimal" at points the certificate rejects, which tlbf reports as
# inaccurate (loudly, as it must), so that check is off for Ipopt by default.
# TLBF_FUZZ_SKIP=name,... sets the list by hand (empty: every check).
export TLBF_FUZZ_SKIP="${TLBF_FUZZ_SKIP-inaccurate:ipopt}"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
findings="$build/findings"
mkdir -p "$findings"

if [ "$mode" = replay ]; then
  t=${1:?usage: tests/fuzz/run.sh replay TARGET FILE...}
  shift
  "$build/fuzz_$t" -timeout=10 -rss_limit_mb=2048 "$@"
  exit $?
fi

summary=()
status=0
run_target() { # target seconds corpus_dir
  local t=$1 secs=$2 corpus=$3 log dict_args=() rc=0
  log="$findings/$t.log"
  local dict
  dict=$(dict_of "$t")
  [ -n "$dict" ] && dict_args=(-dict="$dict")
  echo "== fuzz_$t for ${secs} s (max_len $(max_len_of "$t"), TLBF_FUZZ_SKIP='$TLBF_FUZZ_SKIP')"
  "$build/fuzz_$t" "$corpus" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
    -max_len="$(max_len_of "$t")" "${dict_args[@]}" -artifact_prefix="$findings/$t-" \
    -print_final_stats=1 ${FUZZ_ARGS:-} >"$log" 2>&1 || rc=$?
  local execs
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  [ -n "$execs" ] || execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#')
  if [ "$rc" -ne 0 ]; then
    status=1
    grep -E "ERROR:|fuzz contract violated|runtime error:|SUMMARY" "$log" | head -5 || true
    local repro
    repro=$(sed -n 's/.*[Tt]est unit written to \(.*\)$/\1/p' "$log" | tail -1)
    echo "   FINDING in fuzz_$t: reproducer ${repro:-(none written; see $log)}, log $log"
    summary+=("$(printf '%-12s %8s executions  FINDING %s' "$t" "${execs:-?}" "${repro:-$log}")")
  else
    summary+=("$(printf '%-12s %8s executions  ok (%s s)' "$t" "${execs:-?}" "$secs")")
  fi
}

if [ "$mode" = long ]; then
  t=${1:?usage: tests/fuzz/run.sh long TARGET [SECONDS]}
  grown="$build/grown/$t"
  if [ ! -d "$grown" ]; then
    mkdir -p "$grown"
    cp "tests/fuzz/corpus/$t/"* "$grown/"
  fi
  run_target "$t" "${2:-3600}" "$grown"
else
  targets=("$@")
  [ ${#targets[@]} -gt 0 ] || targets=("${all_targets[@]}")
  for t in "${targets[@]}"; do
    [ -x "$build/fuzz_$t" ] || { echo "tlbf fuzz: no target fuzz_$t" >&2; exit 2; }
    work=$(mktemp -d "${TMPDIR:-/tmp}/tlbf-fuzz-corpus-$t.XXXXXX")
    cp "tests/fuzz/corpus/$t/"* "$work/"
    # the reproducers of fixed (or skipped) findings run first, as seeds
    [ -d "tests/fuzz/regressions/$t" ] && cp "tests/fuzz/regressions/$t/"* "$work/"
    run_target "$t" "${FUZZ_SECONDS:-60}" "$work"
    rm -rf "$work"
  done
fi
echo "== summary"
printf '  %s\n' "${summary[@]}"
exit $status
