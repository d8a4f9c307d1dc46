"""Compare every table cell of two report HTML files: ``python benchmarks/compare_reports.py A.html B.html``.

Prints the number of table rows of each and every row that differs (the FMU hash table and the
versions table excepted: they name builds, not numbers); exit 1 when any differs. Used to check that
a change to the report's rendering leaves its numbers as they were.
"""
import html
import re
import sys


def rows(path):
    """Every table row of the file as 'cell | cell | ...' (plots and scripts removed first)."""
    text = open(path, encoding="utf-8").read()
    text = re.sub(r"<svg.*?</svg>|<script.*?</script>", "", text, flags=re.S)
    out = []
    for table in re.findall(r"<table.*?</table>", text, flags=re.S):
        if "SHA-256" in table or "psmc-cosim</th>" in table:
            continue
        for row in re.findall(r"<tr.*?</tr>", table, flags=re.S):
            cells = re.findall(r"<t[dh].*?</t[dh]>", row, flags=re.S)
            out.append(" | ".join(html.unescape(re.sub(r"<.*?>", "", c)).strip() for c in cells))
    return out


def main(a, b):
    ra, rb = rows(a), rows(b)
    print(f"{len(ra)} rows vs {len(rb)} rows")
    diff = [(x, y) for x, y in zip(ra, rb) if x != y]
    for x, y in diff:
        print("-", x)
        print("+", y)
    n = len(diff) + abs(len(ra) - len(rb))
    print(f"differing rows: {n}")
    return 1 if n else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
