"""Mutation test of the verdicts and of the interval code they rest on: flip each comparison, one
at a time, and see whether the module's tests notice.

For every comparison ``<``, ``<=``, ``>``, ``>=`` in the functions of MODULES, two mutants:
the boundary moved (``<`` <-> ``<=``, ``>`` <-> ``>=``) and the direction reversed (``<`` ->
``>``, ``<=`` -> ``>=``, ...); for every ``and`` / ``or``, the other one; for every call of
``down``/``up`` (the outward rounding of `intervals.arith`), the call removed (``down(x)`` ->
``(x)``: the end point left as rounded to nearest). Each mutant is written over the module's
file, the module's tests (MODULES; ``--tests`` replaces them) run (``pytest -x``), and the file
is put back; a mutant that every test passes is a survivor, printed with its line. Slow (one
pytest per mutant, a few seconds each): not part of the test suite.

    python benchmarks/mutate_checks.py [--tests TEST ...] [--only FILE ...] [--lines N ...] [--list]

``--lines`` keeps the mutants on those lines only (of the ``--only`` modules): a rerun of the survivors.
"""
from __future__ import annotations

import argparse
import ast
import io
import subprocess
import sys
import time
import tokenize
from pathlib import Path

from _markdown import Snippet, add_option

ROOT = Path(__file__).resolve().parents[1]
# The verdict tests: no co-simulation (tests/test_premises.py builds FMUs: its row tests are in test_premise_rows.py).
TESTS = ["tests/test_verdicts.py", "tests/test_verdicts_ndof.py", "tests/test_verdicts_generic.py",
         "tests/test_premise_rows.py", "tests/test_proofs.py"]
PROOF_TESTS = ["tests/test_proof_cases.py", "tests/test_proofs.py"]
SLICE_TESTS = ["tests/test_slice_edges.py", "tests/test_slices.py", "tests/test_slice_proofs.py"]
INTERVAL_TESTS = ["tests/test_intervals_cases.py", "tests/test_intervals.py"]
# module: (the functions whose comparisons decide a verdict (None: every function of the module), its tests)
MODULES = {
    "psmc_cosim/report/context.py": (None, TESTS),        # Context: the gains per coordinate, sup |b_hat|
    "psmc_cosim/report/paper_claims.py": (None, TESTS),   # the paper's figure claims
    "psmc_cosim/report/shared_claims.py": (None, TESTS),  # the claims both reports make
    "psmc_cosim/report/bound_claims.py": (None, TESTS),   # the claims on the bounds of s and e1
    "psmc_cosim/report/plant_claims.py": (None, TESTS),   # the per-coordinate claims of a plant report
    "psmc_cosim/report/faults.py": (None, TESTS),
    "psmc_cosim/analysis/stability.py": ({"is_hurwitz", "surface_properties"}, TESTS),
    "psmc_cosim/verdicts/surface.py": ({"analyze", "_reaching", "_sampling", "_verdict"}, TESTS),
    "psmc_cosim/analysis/conditions.py": ({"reaching_condition", "sampling_condition"}, TESTS),
    "psmc_cosim/verdicts/plant_conditions.py": ({"same_sign", "b_hat_away_from_zero", "dfhat1_dx4_invertible",
                                                 "conditioning", "reaching", "sampling"}, TESTS),
    "psmc_cosim/verdicts/premises.py": ({"premise_checks", "_combine", "range_premise", "_range_one",
                                         "sampled_bound_premise", "_bound_check", "divergence_premise", "on_run"}, TESTS),
    "psmc_cosim/verdicts/overall.py": (None, TESTS),  # ok and the overall verdict line
    # the proved conditions (issue 29) and the interval code under them
    "psmc_cosim/verdicts/proved.py": (None, PROOF_TESTS),
    "psmc_cosim/verdicts/enclosures.py": (None, PROOF_TESTS),
    "psmc_cosim/verdicts/at_point.py": (None, PROOF_TESTS),
    "psmc_cosim/intervals/arith.py": (None, INTERVAL_TESTS),
    "psmc_cosim/intervals/definite.py": (None, ["tests/test_intervals_cases.py", "tests/test_intervals_bnb.py"]),
    "psmc_cosim/intervals/bnb.py": (None, ["tests/test_intervals_cases.py", "tests/test_intervals_bnb.py"]),
    "psmc_cosim/intervals/bound.py": (None, ["tests/test_intervals_cases.py", "tests/test_intervals_bnb.py"]),
    # the tube cut in time: its slices, their boxes and the premise run's check of them
    "psmc_cosim/plants/slices.py": (None, SLICE_TESTS),
    "psmc_cosim/verdicts/slice_premises.py": (None, SLICE_TESTS),
    "psmc_cosim/verdicts/robot_box.py": (None, SLICE_TESTS),
    # the second-order path's corners (their pruning decides which corners are bounded) and its sparse replay
    "psmc_cosim/verdicts/corners.py": (None, ["tests/test_quadratic_batched.py", "tests/test_quadratic.py"]),
    "psmc_cosim/verdicts/supports.py": (None, ["tests/test_supports.py", "tests/test_quadratic_batched.py"]),
    # the import's fit of its margins (its unit tests; the import's own tests run whole imports)
    "psmc_cosim/design/premise_margins.py": ({"fit", "fit_lines"}, [
        "tests/test_premise_margins.py::test_the_fit_narrows_each_side_to_widen_times_the_deviation_never_below_its_floor_nor_above_before",
        "tests/test_premise_margins.py::test_beyond_is_the_farthest_sample_outside_its_slices_box_per_side"]),
}
ROUNDING = {"down", "up"}    # intervals.arith's outward rounding: a call of either is removed
BOUNDARY = {"<": "<=", "<=": "<", ">": ">=", ">=": ">"}
REVERSE = {"<": ">", "<=": ">=", ">": "<", ">=": "<="}
COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">="}


def _functions(tree, names):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and (names is None or node.name in names):
            yield node


def _tokens(source):
    return [t for t in tokenize.generate_tokens(io.StringIO(source).readline)
            if t.type in (tokenize.OP, tokenize.NAME)]


def _between(tokens, start, end, texts):
    """The first token of ``texts`` after position ``start`` and before ``end`` (None inside an
    f-string, one token for Python 3.11's tokenize: text of a message, not a verdict)."""
    return next((t for t in tokens if t.string in texts and start <= t.start and t.end <= end), None)


def sites(source, names):
    """[(line, col, text, replacement, kind)] of every mutant of ``source``'s functions ``names``."""
    tree, tokens, found = ast.parse(source), _tokens(source), set()
    rows = source.splitlines()

    def at(line, byte):  # ast's columns count UTF-8 bytes, tokenize's characters
        return line, len(rows[line - 1].encode("utf-8")[:byte].decode("utf-8"))

    for fn in _functions(tree, names):
        for node in ast.walk(fn):
            if isinstance(node, ast.Compare):
                operands = [node.left, *node.comparators]
                for i, op in enumerate(node.ops):
                    if type(op) not in COMPARE:
                        continue
                    left, right = operands[i], operands[i + 1]
                    tok = _between(tokens, at(left.end_lineno, left.end_col_offset), at(right.lineno, right.col_offset),
                                   {COMPARE[type(op)]})
                    if tok is None:
                        continue
                    found |= {(*tok.start, tok.string, BOUNDARY[tok.string], "boundary"),
                              (*tok.start, tok.string, REVERSE[tok.string], "reversed")}
            elif isinstance(node, ast.BoolOp):
                word = "and" if isinstance(node.op, ast.And) else "or"
                for left, right in zip(node.values, node.values[1:]):
                    tok = _between(tokens, at(left.end_lineno, left.end_col_offset), at(right.lineno, right.col_offset),
                                   {word})
                    if tok is None:
                        continue
                    found.add((*tok.start, word, "or" if word == "and" else "and", "and/or"))
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ROUNDING:
                tok = _between(tokens, at(node.lineno, node.col_offset), at(node.func.end_lineno, node.func.end_col_offset),
                               {node.func.id})
                if tok is not None:
                    found.add((*tok.start, tok.string, "", "rounding removed"))
    return sorted(found)


def mutate(source, line, col, text, replacement):
    lines = source.splitlines(keepends=True)
    row = lines[line - 1]
    assert row[col:col + len(text)] == text, (line, col, text, row)
    lines[line - 1] = row[:col] + replacement + row[col + len(text):]
    return "".join(lines)


def killed(tests):
    """True when the tests fail (or error) on the mutant in place."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests]
    try:
        return subprocess.run(cmd, cwd=ROOT, capture_output=True, timeout=300).returncode != 0
    except subprocess.TimeoutExpired:
        return True


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tests", nargs="+", help="the tests to run on every mutant (default: each module's, MODULES)")
    parser.add_argument("--only", nargs="+", help="some of the modules (paths as in MODULES)")
    parser.add_argument("--lines", nargs="+", type=int, help="only the mutants on these lines (a rerun of survivors)")
    parser.add_argument("--list", action="store_true", help="list the mutants, run nothing")
    add_option(parser)
    args = parser.parse_args(argv)
    snippet, per_module = Snippet.start(), {}
    unknown = [m for m in args.only or () if m not in MODULES]
    if unknown:
        parser.error(f"--only: {', '.join(unknown)} not in MODULES (one of: {', '.join(MODULES)})")
    modules = {m: MODULES[m] for m in args.only} if args.only else MODULES
    plans = {rel: (names, args.tests or tests) for rel, (names, tests) in modules.items()}
    for tests in sorted({tuple(tests) for _, tests in plans.values()}):
        if not args.list and killed(list(tests)):
            print(f"the tests fail before any mutation: {' '.join(tests)}", file=sys.stderr)
            return 2
    total, survivors, t0 = 0, [], time.monotonic()
    for rel, (names, tests) in plans.items():
        path = ROOT / rel
        original = path.read_text(encoding="utf-8")
        mutants = [m for m in sites(original, names) if not args.lines or m[0] in args.lines]
        print(f"{rel}: {len(mutants)} mutants", flush=True)
        per_module[rel] = [len(mutants), len(survivors)]
        try:
            for line, col, text, replacement, kind in mutants:
                total += 1
                where = f"{rel}:{line}:{col + 1}: {text} -> {replacement} ({kind}): {original.splitlines()[line - 1].strip()}"
                if args.list:
                    print("  " + where)
                    continue
                path.write_text(mutate(original, line, col, text, replacement), encoding="utf-8")
                if not killed(tests):
                    survivors.append(where)
                    print("  SURVIVED " + where, flush=True)
        finally:
            path.write_text(original, encoding="utf-8")
        per_module[rel][1] = len(survivors) - per_module[rel][1]
    if args.markdown and not args.list:
        rows = [[f"`{rel}`", n, n - lost, lost] for rel, (n, lost) in per_module.items()]
        rows.append(["all", total, total - len(survivors), len(survivors)])
        extra = "\n".join(["Survivors:", "", *(f"- `{where}`" for where in survivors)]) if survivors else "No survivor."
        snippet.write(args.markdown, ["module", "mutants", "killed", "survived"], rows, extra=extra,
                      note=f"{time.monotonic() - t0:.0f} s; the tests: " + "; ".join(
                          f"{rel}: {' '.join(tests)}" for rel, (_, tests) in plans.items()))
    if not args.list:
        print(f"mutate_checks: {total} mutants, {total - len(survivors)} killed, {len(survivors)} survived "
              f"({time.monotonic() - t0:.0f} s)")
        for where in survivors:
            print("  " + where)
    return 0


if __name__ == "__main__":
    sys.exit(main())
