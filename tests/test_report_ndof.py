"""``psmc report --plant`` for an n-DOF spec (examples/plants/arm2.toml): the runs' per-element
Envelope and trace (checked against the every-step windows), the claims and plots per joint, the
bound tables and the premise table per joint; and the per-coordinate pieces on their own."""
import html
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from psmc_cosim.cosim import scenarios
from psmc_cosim.plants.generate import from_file
from psmc_cosim.report import context, coords, measure, plant_claims, plotted, premise_table, records, shared_claims

from conftest import ARM2

JOINTS = ("shoulder", "elbow")


@pytest.fixture(scope="module")
def arm2_sine(fmu_dir):
    """The arm2 report's sine (k = 1e5) cut to 30 ms, as the report runs it, and its job."""
    spec, names = from_file(ARM2)
    run = scenarios.plant_report_runs(spec, names)[0]
    run = scenarios.PlantRun("sine", "sine", 0.03, 0.03, controller=run.controller, base=run.base, overrides=run.overrides)
    job = next(measure.plan([run], True, fmu_dir))[0]
    return measure.run_one(job), job


def test_ndof_run_traces_and_envelopes_every_element(arm2_sine):
    """Columns and Envelope channels per element; on each bucket inside a window the Envelope's lo
    and hi are the extremes of the window's every-step samples, for q_i and for q_i - q_d,i."""
    o, job = arm2_sine
    assert job.loop.n == 2 and job.channels["plant.q[2]-reference.q_d[2]"] == "5[2]"   # channel 5, element 2
    assert set(o.frame.columns) >= {f"{s}[{i}]" for s in ("plant.q", "reference.q_d", "controller.u", "controller.s")
                                    for i in (1, 2)}
    checked = 0
    for i in (1, 2):
        q, qd, s = f"plant.q[{i}]", f"reference.q_d[{i}]", f"controller.s[{i}]"
        for name, (x_name, y_name) in ((q, (q, None)), (f"{q}-{qd}", (q, qd)), (s, (s, None))):
            env = o.envelope[name]
            for _, w in o.windows:
                x = w[x_name].to_numpy() - (w[y_name].to_numpy() if y_name else 0.0)
                for start in env.index[(env.index >= w.index[0] - 1e-12) & (env.index < w.index[-1] - 1e-12)]:
                    k = int(round((start - w.index[0]) / o.step))
                    bucket = x[k:k + measure.RECORD_EVERY]
                    assert (env.loc[start, "lo"], env.loc[start, "hi"]) == (bucket.min(), bucket.max())
                    checked += 1
    assert checked >= 2 * 3 * plotted.WINDOW_STEPS // measure.RECORD_EVERY
    # the joints are not swapped: the shoulder's reference is offset 0.25 + 0.25 sin(...), the elbow's 0.15 + 0.15 sin(...)
    t = o.t
    for i, (a, off) in enumerate(((0.25, 0.25), (0.15, 0.15)), start=1):
        expected = off + a * np.sin(2 * np.pi * t / 4.0 - np.pi / 2)
        assert np.allclose(o.col(f"reference.q_d[{i}]"), expected, atol=1e-12)
    # the Monitor's max |e_i| over t >= t0 = 15 ms is at least that of every step in the steady window
    t0 = 0.015
    for i in (1, 2):
        seen = max(np.max(np.abs((w[f"plant.q[{i}]"] - w[f"reference.q_d[{i}]"]).to_numpy()[w.index >= t0 - 1e-12]), initial=0.0)
                   for _, w in o.windows)
        assert seen > 0 and o.monitor[f"max_error[{i}]"] >= seen


def _claims(page):
    table = page[page.index('id="claims-table"'):]
    table = table[:table.index("</table>")]
    return [[html.unescape(re.sub(r"<.*?>", "", c, flags=re.S)).strip() for c in re.findall(r"<td.*?>(.*?)</td>", row, flags=re.S)]
            for row in re.findall(r"<tr>(.*?)</tr>", table, flags=re.S)[1:]]


def test_arm2_report_has_claims_and_plots_per_joint(arm2_report):
    html = arm2_report.read_text()
    claims = _claims(html)
    assert len(claims) == len(plant_claims.GENERIC_CHECKS)
    by_claim = {c[0]: c[3] for c in claims}
    # the runs (0.4 s) are shorter than 5 time constants of s^2 + 10 s + 1e4 (10 / c2 = 1 s): no e1 bound row
    e1 = next(c for c in claims if c[0] == "The tracking error is uniformly ultimately bounded")
    assert e1[3].startswith("0 of 0 (run, coordinate) rows") and e1[4] == records.FAILS
    assert all(c[4] in (records.HOLDS, records.CHANGED) for c in claims if c is not e1)   # arm2 meets the others
    tracking = by_claim["PSMC tracks the sine: max |e1| below 1 % of the amplitude"]
    values = [float(x) for x in re.findall(r"(?:shoulder|elbow): ([0-9.e+-]+) rad", tracking)]
    assert len(values) == 2 and all(0 < v < 0.01 * a for v, a in zip(values, (0.25, 0.15)))
    for claim in ("The proxy p chatters while q does not (C(p) > 10 C(q))",
                  "eq. (8): de2/dt = e3 with e3 = fhat1 - fhat1(x1d, x2d, x3, x4)"):
        assert all(f"{j}: " in by_claim[claim] for j in JOINTS)
    assert "every coordinate (c1 = 10000, c2 = 10)" in by_claim["M of (11) is Hurwitz for c1, c2 > 0"]
    titles = re.findall(r'<h2[^>]*>(.*?)</h2>', html)
    assert {"Sinusoidal tracking", "Sliding variable and input", "Proxy vs plant"} <= set(titles)
    for joint in JOINTS:
        for plot in ("position", "tracking error", "sliding variable s", "input u", "k = 100000"):
            assert html.count(f"{joint}: {plot}") >= 1, (joint, plot)
    assert html.count('class="psmc-plot"') == 2 * 5   # per joint: position, error, s, u, proxy
    bounds = html[html.index('id="s-bounds"'):]
    bounds = bounds[:bounds.index("</table>")]
    assert all(f"sine ({j})" in bounds and f"sine_k1 ({j})" in bounds for j in JOINTS)
    for name in ("Reference2", "Arm2PSMC", "Monitor2", "Envelope2"):
        assert f"{name}.fmu" in html


def test_arm2_premise_table_has_a_row_per_joint(arm2_report):
    html = arm2_report.read_text()
    table = html[html.index('id="premise-run"'):]
    table = table[:table.index("</table>")]
    rows = [[re.sub(r"<.*?>|&nbsp;", "", c, flags=re.S).strip() for c in re.findall(r"<td.*?>(.*?)</td>", r, flags=re.S)]
            for r in re.findall(r"<tr.*?>(.*?)</tr>", table, flags=re.S)[1:]]
    premises = [r for r in rows if r[0].startswith("premise:")]
    assert len(premises) == 5 and all(r[1] == "holds" for r in premises)
    joints = [r for r in rows if r[0] in JOINTS]
    assert [r[0] for r in joints] == list(JOINTS) * 4     # q, qd, u, the sampled bound: per joint; divergence: per run
    assert all(r[1] == "holds" for r in joints)
    u_rows = joints[4:6]   # each joint's own range of u, inside operating_range.u = [-40, 40]
    for r in u_rows:
        lo, hi = (float(x) for x in re.search(r"u in \[([^,]+), ([^\]]+)\]", r[2]).groups())
        assert -40 <= lo < hi <= 40
    assert "psmc check --plant arm2.toml --horizon 0.3" in html
    conditions = html[html.index('id="premise-conditions"'):html.index('id="premise-run"')]
    assert conditions.count('class="coordinate"') >= 2   # the reaching condition per joint


def test_hurwitz_per_coordinate_names_the_failing_joint():
    """c2 = -1 on the elbow: s^2 - s + 1e4 has poles 0.5 +- 99.999j (not Hurwitz); the shoulder's
    c2 = 10 gives zeta = c2 / (2 sqrt(c1)) = 0.05."""
    table = {"c1": [1e4, 1e4], "c2": [10.0, -1.0]}   # [controller] as written, and as numbers
    spec = SimpleNamespace(n=2, coordinates=JOINTS, controller=table, gains={k: np.array(v) for k, v in table.items()})
    ctx = context.Context({}, True, spec, {"PSMC": "PSMC"})
    claim, _ = shared_claims.hurwitz_m(ctx)
    assert claim.verdict == records.FAILS
    assert claim.number.startswith("shoulder: poles -5+99.9j, -5-99.9j; zeta = 0.05; elbow: poles 0.5+")


def test_coordinate_views():
    values = {"sup_s": 3.0, "sup_s[1]": 1.0, "sup_s[2]": 3.0, "diverged": 0.0}
    scalar = {"sup_s": 3.0, "diverged": 0.0}   # a Monitor of one coordinate: no elements, its own numbers
    assert coords.monitor(scalar, 0, 1) == scalar and coords.monitor(scalar, 0, 1) is not scalar
    assert coords.monitor(values, 0, 2)["sup_s"] == 1.0 and coords.monitor(values, 1, 2)["sup_s"] == 3.0
    assert coords.monitor(values, 1, 2)["diverged"] == 0.0
    assert coords.name("plant.q", 1, 2) == "plant.q[2]" and coords.name("plant.q", 0, 1) == "plant.q"
    parts = premise_table._split("q[2] (elbow): u in [0, 1]; fails; q[1] (shoulder): u in [2, 3]",
                                 ["q[1] (shoulder): ", "q[2] (elbow): "])
    assert parts == {0: "u in [2, 3]", 1: "u in [0, 1]; fails"}


def test_settle_time_is_the_slowest_coordinate():
    """5 / (zeta wn) = 10 / c2 underdamped; overdamped 10 / (c2 - sqrt(c2^2 - 4 c1)): c1 = 1, c2 = 4
    gives 10 / (4 - sqrt(12)) = 18.66 s, slower than c2 = 10 with c1 = 1e4 (1 s)."""
    system = SimpleNamespace(get=lambda key: {"controller.c1": [1e4, 1.0], "controller.c2": [10.0, 4.0]}[key])
    assert math.isclose(measure.settle_time(system), 10 / (4 - math.sqrt(12)), rel_tol=1e-12)
