"""Line coverage from llvm-cov's lcov exports of the fuzz targets (coverage.sh).

    python3 tests/fuzz/lcov_union.py TARGET.lcov...

Each target compiles its own copy of the FMU's sources (build/fuzz/src/<Name>-fmi<V>/), so a
file's lines are united over the targets that compile it: a line counts as covered when any
target ran it. The shared FMI layer is reported as fmus/fmi/<file>, the rest per model.
Prints a table, the fmus/fmi/ total and the uncovered lines of fmus/fmi/.
"""
from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

FMI_LAYER = ("instance.c", "variables.c", "fmu_state.c", "fmi2Functions.c", "fmi3Functions.c")


def read_lcov(path):
    """{source path: {line: count}} of one lcov file."""
    files, current = {}, None
    for line in Path(path).read_text().splitlines():
        if line.startswith("SF:"):
            current = files.setdefault(line[3:], {})
        elif line.startswith("DA:") and current is not None:
            number, count = line[3:].split(",")[:2]
            current[int(number)] = current.get(int(number), 0) + int(count)
    return files


def key_of(source):
    """fmus/fmi/<file> for the shared layer, <Model>/<file> for a model's own C files, None
    for the harness and the headers."""
    path = Path(source)
    if path.parent.parent.name != "src" or path.suffix != ".c":
        return None
    if path.name in FMI_LAYER:
        return f"fmus/fmi/{path.name}"
    return f"{path.parent.name.rsplit('-fmi', 1)[0]}/{path.name}"


def unite(lcov_paths):
    """{key: ({line: hits over all targets}, a source path)}."""
    lines, sources = defaultdict(lambda: defaultdict(int)), {}
    for lcov in lcov_paths:
        for source, counts in read_lcov(lcov).items():
            key = key_of(source)
            if key is None:
                continue
            sources.setdefault(key, source)
            for number, count in counts.items():
                lines[key][number] += count
    return {k: (dict(v), sources[k]) for k, v in lines.items()}


def percent(covered, total):
    return 100.0 * covered / total if total else 100.0


def main(paths):
    united = unite(paths)
    fmi_covered = fmi_total = 0
    print(f"{'file':34} {'lines':>7} {'missed':>7} {'cover':>8}")
    for key in sorted(united, key=lambda k: (not k.startswith("fmus/fmi/"), k)):
        counts = united[key][0]
        covered = sum(1 for c in counts.values() if c > 0)
        print(f"{key:34} {len(counts):7} {len(counts) - covered:7} {percent(covered, len(counts)):7.2f}%")
        if key.startswith("fmus/fmi/"):
            fmi_covered += covered
            fmi_total += len(counts)
    print(f"{'fmus/fmi/ total':34} {fmi_total:7} {fmi_total - fmi_covered:7} {percent(fmi_covered, fmi_total):7.2f}%")
    for key in sorted(k for k in united if k.startswith("fmus/fmi/")):
        counts, source = united[key]
        text = Path(source).read_text().splitlines()
        for number in sorted(n for n, c in counts.items() if c == 0):
            print(f"  not run: {key}:{number}: {text[number - 1].strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
