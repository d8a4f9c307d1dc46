#!/usr/bin/env bash
# Coverage-guided fuzzing of the FMUs with libFuzzer (Debian's clang and libclang-rt-N-dev).
#
#   tests/fuzz/run.sh RUNS     build every target (each FMU of COMPONENTS x FMI 2 and 3), replay the inputs in
#                              regressions/<target>/, run each target for RUNS executions on its
#                              corpus, end with "fuzz: T targets, E executions, C crashes";
#                              exit 0 only when C is 0
#   tests/fuzz/run.sh --check  only check that clang and its fuzzer runtime are installed
#   tests/fuzz/run.sh --merge  minimize the committed corpus and everything found since into
#                              corpus/<target>/ (edge coverage only, to keep it small)
#
# A target is fuzz_fmi<V>.c + fuzz_common.c linked with the FMU's own sources/ folder, as
# shipped in the FMU (sources.py). The build folder (default build/fuzz, FUZZ_BUILD_DIR) also
# holds the working corpora: new inputs go there, the committed corpus/<target>/ is only read.
# Crash artifacts go to a temporary folder, printed when there are any.
# Environment: FUZZ_JOBS (parallel jobs, default: the number of cores), FUZZ_TARGETS (names
# such as "PSMC-fmi3", default all), FUZZ_ARGS (more libFuzzer flags), CC (default clang).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${FUZZ_BUILD_DIR:-$root/build/fuzz}"
cc="${CC:-clang}"
[[ "$cc" == *clang* ]] || cc=clang # the FMU build's gcc cannot build libFuzzer targets
jobs="${FUZZ_JOBS:-$(nproc)}"
libfuzzer_flags=(-max_len=1024 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1)

die() { echo "$*" >&2; exit 2; }

# The active python3 when it has the package, else the checkout's virtual environment.
python=python3
if ! python3 -c "import psmc_cosim, fmpy" 2>/dev/null && [ -x "$root/.venv/bin/python3" ]; then
  python="$root/.venv/bin/python3"
fi

check_tools() {
  command -v "$cc" >/dev/null 2>&1 ||
    die "fuzz: $cc not found: install Debian's clang and its fuzzer runtime (apt-get install clang libclang-rt-14-dev)"
  local major probe
  major="$("$cc" -dumpversion | cut -d. -f1)"
  probe="$(mktemp -d)"
  echo 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }' >"$probe/p.c"
  if ! "$cc" -fsanitize=fuzzer,address,undefined "$probe/p.c" -o "$probe/p" >/dev/null 2>&1; then
    rm -rf "$probe"
    die "fuzz: clang $major cannot link -fsanitize=fuzzer,address,undefined: install its runtime (apt-get install libclang-rt-$major-dev)"
  fi
  rm -rf "$probe"
}

# Targets and their source folders, "NAME-fmiV DIR" per line, filtered by FUZZ_TARGETS.
list_targets() {
  "$python" "$here/sources.py" "$build" | while read -r target src; do
    if [ -z "${FUZZ_TARGETS:-}" ] || [[ " $FUZZ_TARGETS " == *" $target "* ]]; then echo "$target $src"; fi
  done
}

# Build one target unless its binary is newer than all its inputs and has the same flags.
build_one() {
  local target="$1" src="$2" version="${1##*-fmi}" bin="$build/bin/$1" headers flags
  headers="$("$python" -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")"
  flags="-std=c99 -g -O1 -Wall -Wextra -Werror -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined"
  if [ -x "$bin" ] && [ "$(cat "$bin.flags" 2>/dev/null)" = "$cc $flags" ] &&
     [ -z "$(find "$src" "$here/fuzz_common.c" "$here/fuzz_common.h" "$here/fuzz_fmi$version.c" -newer "$bin" | head -1)" ]; then
    return 0
  fi
  # shellcheck disable=SC2086
  "$cc" $flags -I"$headers" -I"$src" "$here/fuzz_fmi$version.c" "$here/fuzz_common.c" "$src"/*.c \
    -lm -Wl,--wrap=malloc,--wrap=calloc -o "$bin.part" && mv "$bin.part" "$bin" && echo "$cc $flags" >"$bin.flags"
}

# Run "$@" for each target line on stdin, at most $jobs at a time; fail if any failed.
parallel() {
  local failed=0 pids=() line
  while read -r line; do
    # shellcheck disable=SC2086
    "$@" $line </dev/null &
    pids+=($!)
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  done
  for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
  return "$failed"
}

build_all() {
  mkdir -p "$build/bin"
  list_targets >"$build/targets"
  [ -s "$build/targets" ] || die "fuzz: no target matches FUZZ_TARGETS='${FUZZ_TARGETS:-}'"
  parallel build_one <"$build/targets" || die "fuzz: building the targets failed"
}

# The executions of a finished libFuzzer run, from its log.
executions() {
  local n
  n="$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$1" | tail -1)"
  [ -n "$n" ] || n="$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$1" | tail -1)"
  [ -n "$n" ] || n="$(grep -o '^#[0-9]*' "$1" | tail -1 | tr -d '#' || true)"
  echo "${n:-0}"
}

# Replay the target's regression inputs, then fuzz it; write "EXECUTIONS CRASHED" to $out/$target.result.
fuzz_one() {
  local target="$1" bin="$build/bin/$1" work="$build/corpus/$1" corpus="$here/corpus/$1"
  local regressions="$here/regressions/$1" art="$out/$1" n=0 crashed=0 dirs=()
  mkdir -p "$work" "$art"
  if [ -d "$regressions" ] && [ -n "$(ls -A "$regressions")" ]; then
    "$bin" "${libfuzzer_flags[@]}" -artifact_prefix="$art/" "$regressions"/* >"$out/$target.regressions.log" 2>&1 || crashed=1
    n=$(find "$regressions" -type f | wc -l)
  fi
  dirs=("$work")
  [ -d "$corpus" ] && dirs+=("$corpus")
  # shellcheck disable=SC2086
  "$bin" "${libfuzzer_flags[@]}" -runs="$runs" -artifact_prefix="$art/" ${FUZZ_ARGS:-} "${dirs[@]}" \
    >"$out/$target.log" 2>&1 || crashed=1
  [ -z "$(ls -A "$art")" ] || crashed=1
  n=$((n + $(executions "$out/$target.log")))
  echo "$n $crashed" >"$out/$target.result"
}

report() {
  local total=0 crashes=0 targets=0 target src n crashed
  while read -r target src; do
    n=0 crashed=1
    [ -f "$out/$target.result" ] && read -r n crashed <"$out/$target.result"
    targets=$((targets + 1))
    total=$((total + n))
    if [ "$crashed" = 1 ]; then
      crashes=$((crashes + 1))
      echo "fuzz: $target CRASHED after $n executions; artifacts in $out/$target, log $out/$target.log:" >&2
      grep -h -A12 -E "ERROR|runtime error|invariant broken|Test unit written" "$out/$target".*log "$out/$target.log" \
        2>/dev/null | head -40 >&2 || true
    else
      echo "fuzz: $target: $n executions"
    fi
  done <"$build/targets"
  echo "fuzz: $targets targets, $total executions, $crashes crashes"
  [ "$crashes" -eq 0 ]
}

merge_one() {
  local target="$1" bin="$build/bin/$1" corpus="$here/corpus/$1" new="$out/$1.merged"
  mkdir -p "$new" "$corpus" "$build/corpus/$1"
  "$bin" -merge=1 -use_counters=0 "${libfuzzer_flags[@]}" "$new" "$corpus" "$build/corpus/$1" >"$out/$target.merge.log" 2>&1
  find "$corpus" -type f -delete
  cp "$new"/* "$corpus"/ 2>/dev/null || true
  echo "fuzz: $target: $(find "$corpus" -type f | wc -l) inputs, $(cat "$corpus"/* | wc -c) bytes"
}

case "${1:-}" in
  --check) check_tools; exit 0 ;;
  --merge) mode=merge ;;
  ''|*[!0-9]*) die "usage: tests/fuzz/run.sh RUNS | --check | --merge" ;;
  *) mode=fuzz; runs="$1" ;;
esac

check_tools
build_all
out="$(mktemp -d "${TMPDIR:-/tmp}/psmc-fuzz.XXXXXX")"
if [ "$mode" = merge ]; then
  parallel merge_one <"$build/targets"
  rm -rf "$out"
  exit 0
fi
parallel fuzz_one <"$build/targets" || true
if report; then
  rm -rf "$out"
else
  exit 1
fi
