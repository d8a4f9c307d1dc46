"""The report's first phase: every FMU it needs (the runs' components in the containers' FMI
version, and the FMUs the report lists with their checksums) and every run group's container,
built before the first run starts, under a progress bar of its own ("building FMUs"). The run
bar that follows then starts its clock, and so its ETA, when the runs start. When nothing had to
be built, no bar is left but one line ("14 FMUs and 8 containers cached")."""
from __future__ import annotations

import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed, wait
from pathlib import Path

from ..building.build import DEFAULT_BUILD_DIR, ensure_fmu
from ..cosim.container import COMPONENT_FMI_VERSION
from ..plants.symbols import wording

DESC = "psmc report: building FMUs"
DELAY = 1.0   # s: the bar shows once the phase has taken this long (a cached phase shows its one line alone)


def needed_fmus(systems, listed=()):
    """[(name, FMI version)], each once: the components of ``systems`` in COMPONENT_FMI_VERSION
    (what their containers are made of), then ``listed``."""
    inner = [(name, COMPONENT_FMI_VERSION) for system in systems for name in system.instances.values()]
    return list(dict.fromkeys([*inner, *listed]))


def _containers(folder):
    return set((folder / "containers").glob("*.fmu"))


def _build_fmus(fmus, fmu_dir, workers, bar):
    """ensure_fmu of every (name, version) of ``fmus``, ``workers`` compilers at a time; their paths."""
    if not fmus:
        return []
    with ThreadPoolExecutor(max_workers=max(1, min(workers, len(fmus)))) as pool:
        futures = {pool.submit(ensure_fmu, name, version, fmu_dir): f"{name} (FMI {version})" for name, version in fmus}
        if wait(futures, timeout=DELAY).not_done:
            bar.refresh()   # a build is under way: the bar shows from now on (its first update may be far off)
        paths = []
        for future in as_completed(futures):
            paths.append(Path(future.result()))
            bar.set_postfix_str(futures[future], refresh=False)
            bar.update()
    return paths


def _plural(n, word):
    return f"{n} {wording(n, word, word + 's')}"


def build_all(fmus, groups, make_jobs, fmu_dir=None, progress=True, workers=1):
    """Build ``fmus`` [(name, version)], then each group's container: ``make_jobs(group)`` for
    each of ``groups`` (in order), which builds it (cosim.container.cached_container) and returns
    the group's Jobs. Returns [make_jobs(group) for group in groups], every build done."""
    from tqdm import tqdm

    folder = Path(fmu_dir or DEFAULT_BUILD_DIR)
    start, before = time.time(), _containers(folder)
    bar = tqdm(total=len(fmus) + len(groups), desc=DESC, unit="FMU", disable=not progress, file=sys.stderr, delay=DELAY)
    paths = _build_fmus(fmus, fmu_dir, workers, bar)
    jobs = []
    for i, group in enumerate(groups, start=1):
        bar.set_postfix_str(f"container {i}/{len(groups)}", refresh=False)
        jobs.append(make_jobs(group))
        bar.update()
    built_fmus = sum(p.stat().st_mtime >= start for p in paths)
    built_containers = len(_containers(folder) - before)
    if built_fmus or built_containers or not progress:
        bar.set_postfix_str(f"built {_plural(built_fmus, 'FMU')} and {_plural(built_containers, 'container')}")
        bar.close()
    else:
        bar.leave = False
        bar.close()
        print(f"psmc report: {_plural(len(fmus), 'FMU')} and {_plural(len(groups), 'container')} cached", file=sys.stderr)
    return jobs
