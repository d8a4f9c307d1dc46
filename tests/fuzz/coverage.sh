#!/usr/bin/env bash
# Line coverage of the shared FMI layer (fmus/fmi/) and the models reached by the fuzz corpus.
#
#   tests/fuzz/coverage.sh [CORPUS_ROOT]
#
# Builds every target again with clang's source-based coverage (-fprofile-instr-generate
# -fcoverage-mapping, no sanitizers), replays CORPUS_ROOT/<target>/ (default: the committed
# tests/fuzz/corpus) through libFuzzer with -runs=0, and prints llvm-cov's line coverage per
# target and, for each file, the union over the targets that compile it (every target
# compiles its own copy of the layer's files from its FMU's sources/). Needs clang, its fuzzer
# runtime and llvm (llvm-profdata, llvm-cov); build folder: FUZZ_BUILD_DIR/coverage.
# FUZZ_REUSE_SOURCES=1: measure the sources that run.sh extracted last (build/fuzz/src) instead
# of building the FMUs again.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${FUZZ_BUILD_DIR:-$root/build/fuzz}"
corpus_root="$(cd "${1:-$here/corpus}" && pwd)"
cov="$build/coverage"

python=python3
if ! python3 -c "import psmc_cosim, fmpy" 2>/dev/null && [ -x "$root/.venv/bin/python3" ]; then
  python="$root/.venv/bin/python3"
fi
for tool in clang llvm-profdata llvm-cov; do
  command -v "$tool" >/dev/null 2>&1 || { echo "coverage: $tool not found (apt-get install clang llvm)" >&2; exit 2; }
done

headers="$("$python" -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")"
rm -rf "$cov"
mkdir -p "$cov"
if [ -n "${FUZZ_REUSE_SOURCES:-}" ]; then # the sources run.sh last fuzzed, as they are
  for src in "$build"/src/*-fmi[23]; do echo "$(basename "$src") $src"; done >"$cov/targets"
else
  "$python" "$here/sources.py" "$build" >"$cov/targets"
fi

measure() {
  local target="$1" src="$2" version="${1##*-fmi}" bin="$cov/$1"
  clang -std=c99 -g -O0 -fsanitize=fuzzer -fprofile-instr-generate -fcoverage-mapping -I"$headers" -I"$src" \
    "$here/fuzz_fmi$version.c" "$here/fuzz_common.c" "$src"/*.c -lm -Wl,--wrap=malloc,--wrap=calloc -o "$bin"
  mkdir -p "$cov/empty"
  LLVM_PROFILE_FILE="$bin.profraw" "$bin" -runs=0 -max_len=1024 "$cov/empty" "$corpus_root/$target" >"$bin.log" 2>&1
  llvm-profdata merge -o "$bin.profdata" "$bin.profraw"
  llvm-cov export -format=lcov "$bin" -instr-profile="$bin.profdata" >"$bin.lcov"
}

pids=()
while read -r target src; do
  measure "$target" "$src" </dev/null &
  pids+=($!)
  while [ "$(jobs -rp | wc -l)" -ge "$(nproc)" ]; do wait -n || true; done
done <"$cov/targets"
for pid in "${pids[@]}"; do wait "$pid" || { echo "coverage: a target failed, see $cov/*.log" >&2; exit 1; }; done

"$python" "$here/lcov_union.py" "$cov"/*.lcov
