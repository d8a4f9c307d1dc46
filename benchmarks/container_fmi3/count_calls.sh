#!/bin/sh
# Count, with perf uprobes, the calls the container FMU makes per run of N internal
# steps: the fmi-rs wrappers around the nested FMUs' get/set/doStep, and
# alloc::fmt::format::format_inner (one String built by format!). Needs root (uprobes)
# and perf; the probes live in the group "cfmi3" and are removed on exit.
#
#   sh benchmarks/container_fmi3/count_calls.sh [N]      (default N = 10000)
#
# The offsets are those of fmpy 0.3.32's x86_64-linux container_fmu.so (file offset =
# symbol address - 0x1000, see `readelf -lW`); the script checks the build id first.
set -eu
N=${1:-10000}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
PY=$ROOT/.venv/bin/python
WORK=$(mktemp -d /tmp/cfmi3_count.XXXXXX)
trap 'perf probe -q -d "cfmi3:*" 2>/dev/null || true; rm -rf "$WORK"' EXIT

OPENBLAS_NUM_THREADS=1 "$PY" - "$WORK" <<'EOF'
import sys, zipfile
from pathlib import Path
from psmc_cosim import scenarios
from psmc_cosim.container import build_container
work = Path(sys.argv[1])
s = scenarios.get("sine").system()
for v in (2, 3):
    zipfile.ZipFile(build_container(s, 1e-5, work / f"{v}.fmu", fmi_version=v, fmu_dir=work / "fmus")).extractall(work / f"x{v}")
EOF

EXPECTED=c32b5d118585fd4dac760fc5859a067bb2b3952a
for v in 2 3; do
  dir=$([ $v = 2 ] && echo linux64 || echo x86_64-linux)
  SO=$WORK/x$v/binaries/$dir/container_fmu.so
  file "$SO" | grep -q "$EXPECTED" || { echo "container_fmu.so is not the build these offsets are for" >&2; exit 1; }
  for p in format_inner:eccd0 FMU3_getFloat64:8c980 FMU3_setFloat64:8cd40 FMU3_doStep:8ff50 \
           FMU2_getReal:84090 FMU2_setReal:841f0 FMU2_doStep:98a80; do
    name=${p%%:*}; addr=${p##*:}
    perf probe -q -x "$SO" -a "cfmi3:v${v}_$name=0x$(printf %x $((0x$addr - 0x1000)))"
  done
  echo "== FMI $v container, sine loop, $N internal steps, output every 100"
  OPENBLAS_NUM_THREADS=1 perf stat -x, -e "cfmi3:v${v}_*" "$PY" -c "
from fmpy import simulate_fmu
simulate_fmu('$WORK/x$v', stop_time=$N * 1e-5, step_size=1e-3, output_interval=1e-3)" 2>&1 \
    | awk -F, -v n="$N" '{ sub("cfmi3:v[23]_", "", $3); printf "%-16s %8d  (%.2f per internal step)\n", $3, $1, $1 / n }'
done
