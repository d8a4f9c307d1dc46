"""Every verdict, asserted: each check of the report (report/paper_claims.py, shared_claims.py,
bound_claims.py, faults.py), of ``psmc check`` (verdicts/surface.py) and of a plant spec
(verdicts/plant_conditions.py) on small synthetic inputs (Outcome objects with the Monitor's numbers,
bound rows, fault numbers), once where it holds and once where it does not, at the boundary of
its comparison where it has one (so that < for <=, or a reversed comparison, fails a test). No
co-simulation runs.

benchmarks/mutate_checks.py flips each comparison of those modules in turn and runs this
file: see the README (Tests that can fail) for its result."""
import math

import numpy as np
import pandas as pd
import pytest
import sympy

from psmc_cosim import figures
from psmc_cosim.analysis import bounds, conditions, stability
from psmc_cosim.cosim import scenarios
from psmc_cosim.plants import spec as plant_spec
from psmc_cosim.report import bound_claims, context, faults, paper_claims, plant_claims, robustness, shared_claims
from psmc_cosim.report.records import CHANGED, FAILS, HOLDS, Outcome
from psmc_cosim.plants.load import load
from psmc_cosim.report.measure import settle_time
from psmc_cosim.verdicts import plant_conditions, surface

T = np.linspace(0.0, 2.0, 201)
COLUMNS = ("plant.q", "reference.q_d", "controller.p", "controller.u", "plant.u_applied", "plant.f_contact")
up = math.nextafter  # up(x, inf): the next double above x


def outcome(key, scenario="sine", controller="PSMC", monitor=None, diverged_at=None, t=T, cols=None, **run):
    """An Outcome of a Run that was never run: the Monitor's numbers and columns given."""
    frame = pd.DataFrame({c: np.zeros_like(t) for c in COLUMNS} | (cols or {}), index=pd.Index(t, name="time"))
    return Outcome(scenarios.Run(key, scenario, float(t[-1]), float(t[-1]), controller=controller, **run), frame,
                   diverged_at, monitor=dict(monitor or {}))


@pytest.fixture(autouse=True)
def no_drawing():
    """Sections' figures are deferred, never drawn: the checks' verdicts only."""
    with figures.deferring() as calls:
        yield calls


def verdict(result):
    claim, _ = result
    return None if claim is None else claim.verdict


def ctx_of(*outcomes, spec=None):
    return context.Context({o.run.key: o for o in outcomes}, quick=False, spec=spec)


# ---------------------------------------------------------------- bound rows
S_MONITOR = dict(reaching_time=0.5, sup_gd=3.0, sup_g=9.0, sup_acc=20.0, sup_slip=1e-3, sup_qdd=1.0, sup_d=0.2,
                 max_dfhat1_dx2=-1.0, sup_w=0.5, sup_s=0.0)


def s_bound(o):
    """B of the run from analysis/bounds.py, as s_bound_rows must compute it."""
    system, m = o.run.system(), o.monitor
    P, D, c1, k = (system.get(f"controller.{n}") for n in ("P", "D", "c1", "k"))
    W = bounds.step_perturbation(o.run.step, m["sup_gd"], m["sup_g"], P, D, c1, 1.0 / system.get("controller.m_hat"),
                                 m["sup_acc"], m["sup_slip"], m["sup_qdd"])
    return bounds.sampled_bound(o.run.step, k, system.get("controller.lambda"), W)


@pytest.mark.parametrize("where,holds", [(0.5, True), (1.0, True), ("above", False), (2.0, False)])
def test_s_bound_row_holds_up_to_b(where, holds):
    o = outcome("sine", monitor=S_MONITOR)
    B = s_bound(o)
    o.monitor["sup_s"] = up(B, math.inf) if where == "above" else where * B
    row = bound_claims.s_bound_rows(o, False)
    assert row["sampled"] == B and row["holds"] is holds


@pytest.mark.parametrize("sup_w,sup_s,lemma", [
    (0.5, 1.5, True), (0.5, up(1.5, 2.0), False), (1.0, 2.0, True), (up(1.0, 2.0), 0.0, None), (0.5, 0.1, True)])
def test_s_bound_row_lemma_below_kh_plus_w(sup_w, sup_s, lemma):
    """k h = 1e5 * 1e-5 = 1: the lemma |s| <= k h + sup |w| is checked where sup |w| <= k h."""
    o = outcome("sine", monitor=S_MONITOR | dict(sup_w=sup_w, sup_s=sup_s))
    assert bound_claims.s_bound_rows(o, False)["lemma"] is lemma


@pytest.mark.parametrize("change", [dict(diverged_at=0.3), dict(reaching_time=math.inf)])
def test_no_s_bound_row_without_reaching(change):
    o = outcome("sine", monitor=S_MONITOR | {k: v for k, v in change.items() if k != "diverged_at"},
                diverged_at=change.get("diverged_at"))
    assert bound_claims.s_bound_rows(o, False) is None


def e_outcome(reach, sup_e1, kappa=0.01, controller="PSMC", jumps=0, diverged_at=None):
    return outcome("sine", controller=controller, diverged_at=diverged_at,
                   monitor=dict(reaching_time=reach, jumps=jumps, kappa=kappa, sup_e1_settled=sup_e1))


def e_bound():
    system = scenarios.Run("x", "sine", 2.0, 2.0).system()
    return stability.ultimate_bounds(system.get("controller.c1"), system.get("controller.c2"), 0.01)[0]


@pytest.mark.parametrize("where,holds", [(0.5, True), (1.0, True), ("above", False)])
def test_e_bound_row_holds_up_to_kappa_g1(where, holds):
    bound = e_bound()
    row = bound_claims.e_bound_row(e_outcome(0.1, up(bound, math.inf) if where == "above" else where * bound), False)
    assert row["bound"] == bound and row["holds"] is holds


def test_e_bound_row_needs_time_to_settle_after_reaching():
    last = T[-1] - settle_time(scenarios.Run("x", "sine", 2.0, 2.0).system())
    assert last > 0
    assert bound_claims.e_bound_row(e_outcome(math.nextafter(last, -math.inf), 0.0), False) is not None
    assert bound_claims.e_bound_row(e_outcome(last, 0.0), False) is None
    assert bound_claims.e_bound_row(e_outcome(0.1, 0.0, jumps=1), False) is None
    assert bound_claims.e_bound_row(e_outcome(0.1, 0.0, controller="PID"), False) is None
    assert bound_claims.e_bound_row(e_outcome(0.1, 0.0, diverged_at=1.0), False) is None


def test_bound_claims_count_the_working_surface_and_name_the_literal_surfaces_rows():
    """A run of the literal surface (a robot at h = 1 ms tracks there, the paper's plant diverges) has
    no premise for B (its ds/dt is not -k sgn s - lambda s + g d) nor for kappa ||g||_1: its rows are
    not counted, and the claims say so with its measured sup |w| / W, sup |s| / B and sup |e1| / bound.
    The working run is within both bounds, the literal one 3 times above: the verdicts hold."""
    e = dict(jumps=0, kappa=0.01)
    base = S_MONITOR | e | dict(reaching_time=0.1)
    working = outcome("sine", monitor=base | dict(sup_e1_settled=0.5 * e_bound()))
    B = s_bound(working)
    working.monitor["sup_s"] = 0.5 * B
    literal = outcome("sine_literal", monitor=base | dict(sup_s=3.0 * B, sup_w=4.0, sup_e1_settled=3.0 * e_bound()),
                      overrides={"controller.surface": "literal"})
    W = bounds.step_perturbation(1e-5, 3.0, 9.0, *(working.run.system().get(f"controller.{g}") for g in ("P", "D", "c1")),
                                 1.0 / working.run.system().get("controller.m_hat"), 20.0, 1e-3, 1.0)
    ctx = ctx_of(working, literal)
    s_rows, e_rows = bound_claims.bound_rows(ctx)
    assert [r["key"] for r in s_rows] == [r["key"] for r in e_rows] == ["sine"]
    assert [r["key"] for r in ctx.memo(bound_claims.literal_rows)[0]] == ["sine_literal"]
    s_claim, _ = bound_claims.sampled_bound_s(ctx)
    assert s_claim.verdict == CHANGED
    assert s_claim.number == ("1 of 1 runs within B; not counted: the literal surface's runs (1), where B has no premise: with "
                              "e3 = fhat1 - fhat1(x1d, x2d, x3, x4) the law does not make ds/dt = -k sgn s - lambda s + (C2 + J2) d "
                              f"(measured there: sup |w| up to {4.0 / W:.3g} W, sup |s| up to 3 B)")
    e_claim, _ = bound_claims.bound_e1(ctx)
    assert e_claim.verdict == HOLDS and e_claim.number.startswith("1 of 1 runs within the bound; not counted: the literal ")
    assert e_claim.number.endswith("(measured there: sup |e1| up to 3 times the bound)")
    alone = ctx_of(outcome("sine", monitor=working.monitor))
    assert "not counted" not in bound_claims.sampled_bound_s(alone)[0].number


# ---------------------------------------------------------------- the report's claims
class Spec:
    """A scalar plant spec's [controller] table (Context.gains reads it)."""

    n, coordinates, units = 1, ("q",), {}

    def __init__(self, **controller):
        self.controller, self.n = controller, 1


@pytest.mark.parametrize("c1,c2,expected", [(1e4, 10.0, HOLDS), (1e4, 0.0, FAILS), (0.0, 10.0, FAILS),
                                            (1e4, -1.0, FAILS), (-1.0, 10.0, FAILS)])
def test_hurwitz_m(c1, c2, expected):
    assert verdict(shared_claims.hurwitz_m(ctx_of(spec=Spec(c1=c1, c2=c2)))) == expected


def sine_pair(e_max):
    return (outcome("sine", monitor=dict(max_error=e_max)), outcome("sine_k1", monitor=dict(max_error=1e-2)))


@pytest.mark.parametrize("factor,expected", [(0.5, HOLDS), (1.0, FAILS), (2.0, FAILS)])
def test_fig_2_3_tracking_below_one_percent_of_15_mm(factor, expected):
    assert verdict(paper_claims.fig_2_3_tracking(ctx_of(*sine_pair(factor * (0.01 * 0.015))))) == expected


@pytest.mark.parametrize("factor,expected", [(0.5, HOLDS), (1.0, FAILS), (2.0, FAILS)])
def test_tracking_below_one_percent_of_the_amplitude(factor, expected):
    amp = abs(scenarios.Run("x", "sine", 2.0, 2.0).system().get("reference.amplitude"))
    assert verdict(plant_claims.tracking(ctx_of(*sine_pair(factor * 0.01 * amp)))) == expected


@pytest.mark.parametrize("check,key", [(paper_claims.fig_4_chattering, "sine_large_k"),
                                       (plant_claims.proxy_vs_plant_chattering, "sine")])
@pytest.mark.parametrize("ratio,diverged,expected", [(11.0, None, HOLDS), (10.0, None, FAILS), (1.0, None, FAILS),
                                                     (11.0, 0.5, FAILS)])
def test_proxy_chatters_more_than_ten_times_the_plant(check, key, ratio, diverged, expected):
    o = outcome(key, monitor=dict(chattering_p=ratio * 0.25, chattering_q=0.25, max_error=1e-5), diverged_at=diverged)
    assert verdict(check(ctx_of(o))) == expected


def jump_monitor(*jumps):
    """The Monitor's jump outputs for jumps (time, size, overshoot %, settling s)."""
    m = {"jumps": float(len(jumps))}
    for j, (t, size, ov, ts) in enumerate(jumps, start=1):
        m |= {f"jump{j}_time": t, f"jump{j}_size": size, f"jump{j}_overshoot": ov, f"jump{j}_settling": ts}
    return m


def gap(key, overshoot):
    """A gap run whose last upward jump (t = 1.2 s) has ``overshoot``; a downward jump and one of
    size 0 after it overshoot by 50 % (a check that took them would see 50)."""
    return outcome(key, "gap", controller="PID" if "pid" in key else "PSMC",
                   monitor=jump_monitor((0.2, 0.03, 50.0, 0.1), (1.2, 0.03, overshoot, 0.1), (1.5, -0.03, 50.0, 0.1),
                                        (1.8, 0.0, 50.0, 0.1)))


@pytest.mark.parametrize("os_psmc,os_c2,expected", [(4.9, 50.0, HOLDS), (5.0, 4.9, CHANGED), (5.0, 5.0, FAILS),
                                                    (50.0, 3.0, CHANGED), (4.0, None, HOLDS), (6.0, None, FAILS)])
def test_fig_5_gap_overshoot_below_5_percent(os_psmc, os_c2, expected):
    runs = [gap("gap_psmc", os_psmc), gap("gap_pid", 20.0)]
    runs += [gap("gap_psmc_c2_200", os_c2)] if os_c2 is not None else \
        [outcome("gap_psmc_c2_200", "gap", monitor=jump_monitor((1.5, -0.03, 0.0, 0.1)))]
    assert verdict(paper_claims.fig_5_gap(ctx_of(*runs))) == expected


def test_fig_5_gap_needs_an_upward_jump():
    down = outcome("gap_psmc", "gap", monitor=jump_monitor((1.5, -0.03, 0.0, 0.1), (1.8, 0.0, 0.0, 0.1)))
    assert paper_claims.fig_5_gap(ctx_of(down, gap("gap_pid", 20.0), gap("gap_psmc_c2_200", 1.0))) == (None, None)


def square(key, overshoot, settling, controller="PSMC"):
    """A square-wave run whose first upward jump (t = 1 s) has ``overshoot`` and ``settling``;
    a downward jump and one of size 0 before it have other numbers."""
    return outcome(key, "square", controller=controller,
                   monitor=jump_monitor((0.2, -4.0, 90.0, 1.9), (0.5, 0.0, 90.0, 1.9), (1.0, 4.0, overshoot, settling),
                                        (1.5, 4.0, 90.0, 1.9)) | dict(chattering_q=0.1))


def square_ctx(ov_psmc=1.0, ov_large=10.0, ts_psmc=0.2, ts_small=1.0):
    return ctx_of(square("square_psmc", ov_psmc, ts_psmc), square("square_pid_large", ov_large, 0.3, "PID"),
                  square("square_pid_small", 0.0, ts_small, "PID"))


@pytest.mark.parametrize("ov_psmc,expected", [(9.0, HOLDS), (10.0, FAILS), (11.0, FAILS)])
def test_fig_6_psmc_overshoots_less_than_pid_large(ov_psmc, expected):
    assert verdict(paper_claims.fig_6_square_overshoot(square_ctx(ov_psmc=ov_psmc))) == expected


@pytest.mark.parametrize("ts_small,expected", [(0.41, HOLDS), (0.4, FAILS), (0.1, FAILS)])
def test_fig_7_small_pid_settles_more_than_twice_as_late(ts_small, expected):
    assert verdict(paper_claims.fig_7_square_settling(square_ctx(ts_psmc=0.2, ts_small=ts_small))) == expected


def test_figs_6_7_need_an_upward_jump_in_every_run():
    ctx = square_ctx()
    ctx.res["square_pid_small"] = outcome("square_pid_small", "square", "PID",
                                          monitor=jump_monitor((0.2, -4.0, 0.0, 0.1), (0.5, 0.0, 0.0, 0.1)))
    assert paper_claims.fig_6_square_overshoot(ctx) == (None, None) and paper_claims.fig_7_square_settling(ctx) == (None, None)


@pytest.mark.parametrize("ci_psmc,ci_k1,expected", [(0.5, 50.0, HOLDS), (1.0, 0.5, CHANGED), (1.0, 1.0, FAILS),
                                                    (2.0, 3.0, FAILS)])
def test_fig_8_9_psmc_control_chatters_below_1_percent_of_smc(ci_psmc, ci_k1, expected):
    runs = (outcome("sine_smc", controller="SMC", monitor=dict(chattering_u=100.0)),
            outcome("sine", monitor=dict(chattering_u=ci_psmc)), outcome("sine_k1", monitor=dict(chattering_u=ci_k1)))
    assert verdict(paper_claims.fig_8_9_control_chattering(ctx_of(*runs))) == expected


def test_fig_8_9_draws_the_psmc_over_the_smc_runs_span(no_drawing):
    """The figure's one comparison: the PSMC's u up to the end of the (shorter) SMC run."""
    short = np.linspace(0.0, 1.0, 101)
    runs = (outcome("sine_smc", controller="SMC", monitor=dict(chattering_u=100.0), t=short),
            outcome("sine", monitor=dict(chattering_u=0.5)), outcome("sine_k1", monitor=dict(chattering_u=0.5)))
    paper_claims.fig_8_9_control_chattering(ctx_of(*runs))
    (series, *_), = [args for _, args in no_drawing]
    t = {label: t for label, t, _ in series}["u, PSMC k = 1e5"]
    assert t[0] == 0.0 and t[-1] == 1.0


@pytest.mark.parametrize("gap_small,gap_large,expected", [(0.0, 0.0, HOLDS), (0.5e-9, 0.0, HOLDS),
                                                           (1e-9, 0.0, FAILS), (0.0, 1e-9, FAILS), (0.0, 1e-3, FAILS)])
def test_proxy_mass_changes_q_by_less_than_1e_9(gap_small, gap_large, expected):
    q = np.sin(np.linspace(0.0, math.pi, len(T)))  # max 1 at the middle, 0 at both ends
    assert q.max() == 1.0 and q[0] == 0.0

    def moved(dq):
        return q + np.where(np.arange(len(T)) == 0, dq, 0.0)

    runs = (outcome("sine", cols={"plant.q": q}), outcome("sine_mp_small", cols={"plant.q": moved(gap_small)}),
            outcome("sine_mp_large", cols={"plant.q": moved(gap_large)}))
    assert verdict(shared_claims.proxy_mass_arbitrary(ctx_of(*runs))) == expected


@pytest.mark.parametrize("diverged,expected", [(None, HOLDS), (0.7, CHANGED)])
def test_literal_surface_diverges_so_the_working_one_is_a_change(diverged, expected):
    runs = (outcome("sine_literal", diverged_at=diverged), outcome("sine", monitor=dict(max_error=1e-5)))
    assert verdict(shared_claims.literal_vs_working_surface(ctx_of(*runs))) == expected


def with_rows(s_rows=(), e_rows=(), *outcomes):
    ctx = ctx_of(*outcomes)
    ctx.cache[bound_claims.bound_rows] = (list(s_rows), list(e_rows))
    return ctx


def s_row(literal=-1.0, holds=True):
    return dict(literal=literal, holds=holds, sup_s=0.5, sampled=1.0, key="k", h=1e-5, k=1e5)


@pytest.mark.parametrize("literals,expected", [((-1.0, -2.0), FAILS), ((-1.0, 0.0), HOLDS), ((-1.0, 3.0), HOLDS)])
def test_theorem_1_literal_fails_when_16_is_negative_everywhere(literals, expected):
    assert verdict(bound_claims.theorem_1_literal(with_rows([s_row(x) for x in literals]))) == expected


@pytest.mark.parametrize("holds,expected", [((True, True), CHANGED), ((True, False), FAILS), ((False,), FAILS)])
def test_sampled_bound_s_every_run_within_b(holds, expected):
    assert verdict(bound_claims.sampled_bound_s(with_rows([s_row(holds=h) for h in holds]))) == expected


@pytest.mark.parametrize("holds,expected", [((True, True), HOLDS), ((True, False), FAILS), ((), FAILS)])
def test_bound_e1_every_run_within_kappa_g1(holds, expected):
    assert verdict(bound_claims.bound_e1(with_rows((), [dict(holds=h) for h in holds]))) == expected


@pytest.mark.parametrize("s_holds,e_holds,expected", [
    ((True, True, True), (True, True, True), CHANGED), ((True, None, True), (True, True, True), FAILS),
    ((True, True, True), (True, False, True), FAILS), ((True, True, False), (True, True, True), FAILS),
    ((True, True, True), (None, True, True), FAILS)])
def test_robustness_every_monte_carlo_run_within_both_bounds(monkeypatch, s_holds, e_holds, expected):
    """The Monte Carlo runs' bound rows (None: no row, e.g. no reaching) decide."""
    mc = [outcome(f"{robustness.PREFIX}uncertainty_{i}", monitor=dict(i=i)) for i in range(3)]
    rows = {"s": [None if h is None else s_row(holds=h) for h in s_holds],
            "e": [None if h is None else dict(holds=h) for h in e_holds]}
    monkeypatch.setattr(bound_claims, "s_bound_rows", lambda o, quick: rows["s"][o.monitor["i"]])
    monkeypatch.setattr(bound_claims, "e_bound_row", lambda o, quick: rows["e"][o.monitor["i"]])
    assert verdict(bound_claims.robustness_check(with_rows((), (), *mc))) == expected


def test_robustness_without_monte_carlo_runs_is_no_claim():
    assert bound_claims.robustness_check(with_rows()) == (None, None)


# ---------------------------------------------------------------- faults
def fault_nums(overshoot=1.0, force=10.0, pid_force=20.0, diverged=None, c2=None):
    """Fault numbers of every fault run: actuator loss and contact end (a window), sensor noise
    does not; the PSMC's ``overshoot``/``force`` on both ending faults, the PID's force
    ``pid_force``; ``c2`` (overshoot, force) of the PSMC with c2 = 200."""
    def ending(ov, f, div=None):
        return dict(window=(1.0, 2.0), overshoot=ov, force=f, diverged_at=div)

    nums = {}
    for name in ("actuator_loss", "contact"):
        nums[f"{name}_psmc"] = ending(overshoot, force, diverged)
        nums[f"{name}_pid"] = ending(30.0, pid_force)
        if c2 is not None:
            nums[f"{name}_psmc_c2_200"] = ending(*c2)
    for v in ("psmc", "pid", "psmc_c2_200"):
        nums[f"sensor_noise_{v}"] = dict(diverged_at=None, overshoot=99.0, force=1e9)
    return nums


@pytest.mark.parametrize("nums,expected", [
    (fault_nums(), HOLDS),
    (fault_nums(overshoot=5.0, c2=(4.9, 19.0)), CHANGED),
    (fault_nums(overshoot=5.0, c2=(5.0, 10.0)), FAILS),
    (fault_nums(force=20.0, c2=(1.0, 19.9)), CHANGED),
    (fault_nums(force=20.0, c2=(1.0, 20.0)), FAILS),
    (fault_nums(force=20.0), FAILS),
    (fault_nums(diverged=0.5, c2=(1.0, 10.0)), CHANGED),
    (fault_nums(diverged=0.5), FAILS),
])
def test_fault_verdict_overdamped_and_below_the_pid_force(nums, expected):
    assert faults.fault_verdict(nums) == expected


def test_fault_verdict_needs_every_ending_fault():
    nums = fault_nums()
    nums["contact_psmc"]["overshoot"] = 6.0
    assert faults.fault_verdict(nums) == FAILS
    nums["contact_psmc_c2_200"] = dict(nums["actuator_loss_psmc"])
    assert faults.fault_verdict(nums) == CHANGED


FAULT_MONITOR = dict(peak_u=5.0, peak_contact=7.0, fault_start_time=1.0, fault_error=0.1, recovery_overshoot=2.0,
                     recovery_settling=0.3, recovery_force=3.0, max_error=1e-4, noise_q_std=0.0, noise_qd_std=0.0,
                     chattering_u=1.0)


@pytest.mark.parametrize("end,window", [(0.0, True), (1.5, True), (-1.0, False)])
def test_fault_numbers_have_a_window_when_the_fault_ends(end, window):
    n = faults.fault_numbers(outcome("actuator_loss_psmc", "actuator_loss", monitor=FAULT_MONITOR | dict(
        fault_end_time=end)), False)
    assert ("window" in n) is window and (n["force"] == 3.0 if window else n["max_error"] == 1e-4)


# ---------------------------------------------------------------- psmc check (verdicts/surface.py)
@pytest.mark.parametrize("c1,c2,hurwitz", [(1.0, 1.0, True), (0.0, 1.0, False), (1.0, 0.0, False),
                                           (-1.0, 1.0, False), (1.0, -1.0, False), (-1.0, -1.0, False)])
def test_is_hurwitz_exactly_for_positive_c1_and_c2(c1, c2, hurwitz):
    assert stability.is_hurwitz(c1, c2) is hurwitz
    assert surface.analyze(c1, c2).hurwitz is hurwitz and surface.analyze(c1, c2).ok is hurwitz


@pytest.mark.parametrize("k,holds", [(4.0, False), (up(4.0, 5.0), True), (3.0, False), (10.0, True)])
def test_reaching_condition_k_above_c2_minus_d_over_m_hat_times_dmax(k, holds):
    """|c2 - D/m_hat| dmax = |10 - 1/0.5| * 0.5 = 4."""
    r = conditions.reaching_condition(10.0, k, 1.0, 0.5, m_hat=0.5, lam=1.0)
    assert r.required_k == 4.0 and r.holds is holds
    assert r.s_bound == max(0.0, 4.0 - k)


@pytest.mark.parametrize("c2,speed", [(10.0, (10.0 * 0.5 - 1.0) / 2.0), (2.0, None), (1.0, None)])
def test_reaching_worst_case_speed_only_where_c2_exceeds_d_over_m_hat(c2, speed):
    assert conditions.reaching_condition(c2, 1.0, 1.0, 0.5, m_hat=0.5, c_hat=2.0).worst_case_speed == speed


@pytest.mark.parametrize("step,holds", [(1.0, True), (up(1.0, 2.0), False), (0.5, True), (2.0, False)])
def test_sampling_condition_h_at_most_d_over_p(step, holds):
    s = conditions.sampling_condition(step, 4.0, 4.0)
    assert s.holds is holds
    assert plant_conditions.sampling(step, 4.0, 4.0).holds is holds


@pytest.mark.parametrize("k,step,ok,word", [(10.0, 1e-3, True, "OK"), (4.0, 1e-3, False, "FAIL"),
                                            (10.0, 1.0, False, "FAIL"), (4.0, 1.0, False, "FAIL")])
def test_analyze_ok_only_when_every_checked_condition_holds(k, step, ok, word):
    r = surface.analyze(1e4, 10.0, k=k, D=1.0, dmax=0.5, m_hat=0.5, P=10.0, step=step)
    assert r.ok is ok and r.verdict.startswith(word + ":")
    assert r.reaching.holds is (k > 4.0) and r.sampling.holds is (step <= 0.1)


def test_analyze_not_hurwitz_is_not_ok_even_when_conditions_hold():
    r = surface.analyze(1e4, -10.0, k=1e9, D=1.0, dmax=0.5, m_hat=0.5, P=10.0, step=1e-3)
    assert not r.ok and r.verdict.startswith("NOT HURWITZ") and r.reaching.holds and r.sampling.holds


# ---------------------------------------------------------------- plant spec conditions (verdicts/plant_conditions.py)
PLANT = """name = "Toy"
[parameters]
a = {{ value = 1.0 }}
d0 = {{ value = 0.5 }}
[plant]
f = "-a*qd"
b = "1"
d = "d0"
[model]
f = "-a_hat*qd"
b = "{b_hat}"
[model.parameters]
a_hat = {{ value = 1.0 }}
[operating_range]
q = [{q_lo}, 1.0]
qd = [-1.0, 1.0]
{u}
"""


def toy(tmp_path, b_hat="1", q_lo=-1.0, u="u = [-1.0, 1.0]"):
    """The toy spec, with ``b_hat`` put in after loading (the loader itself refuses a b̂ that
    reaches 0: the checks must refuse it too, on their own)."""
    path = tmp_path / "toy.toml"
    path.write_text(PLANT.format(b_hat="1", q_lo=q_lo, u=u), encoding="utf-8")
    return load(path).with_scalars(b_hat=sympy.sympify(b_hat, locals=plant_spec.STATE))


@pytest.mark.parametrize("b_hat,q_lo,holds", [("1", -1.0, True), ("-2", -1.0, True), ("q", 0.0, False),
                                              ("q + 0.025", -1.0, False), ("q + 2", -1.0, True)])
def test_b_hat_bounded_away_from_zero_with_one_sign(tmp_path, b_hat, q_lo, holds):
    """q + 0.025 on [-1, 1] changes sign between grid points (never 0 on the grid)."""
    assert plant_conditions.b_hat_away_from_zero(toy(tmp_path, b_hat, q_lo)).holds is holds


@pytest.mark.parametrize("b_hat,q_lo,holds", [("1", -1.0, True), ("q", 0.0, False), ("q + 0.025", -1.0, True)])
def test_dfhat1_dx4_invertible(tmp_path, b_hat, q_lo, holds):
    assert plant_conditions.dfhat1_dx4_invertible(toy(tmp_path, b_hat, q_lo), 1.0).holds is holds


@pytest.mark.parametrize("k,holds", [("need", False), ("above", True), (1.0, False), (100.0, True)])
def test_plant_reaching_k_above_sup_g_times_sup_d(tmp_path, k, holds):
    """g = c2 - a_hat - b_hat D = 10 - 1 - 1 = 8, d = d0 = 0.5: k must exceed 4 (as computed)."""
    need = plant_conditions.reaching(toy(tmp_path), 10.0, 1.0, 1.0).value
    assert need == pytest.approx(4.0, rel=1e-12)
    k = {"need": need, "above": up(need, math.inf)}.get(k, k)
    assert plant_conditions.reaching(toy(tmp_path), 10.0, k, 1.0).holds is holds


def test_plant_reaching_unchecked_without_an_input_range(tmp_path):
    assert plant_conditions.reaching(toy(tmp_path, u=""), 10.0, 1e9, 1.0).holds is None


# ---------------------------------------------------------------- what the verdicts are made of
def test_bound_tables_take_the_psmc_runs_without_faults_or_robustness():
    e = dict(jumps=0, kappa=0.01, sup_e1_settled=0.0)
    res = [outcome("sine", monitor=S_MONITOR | e), outcome("sine_pid", controller="PID", monitor=S_MONITOR | e),
           outcome("loss", "actuator_loss", monitor=S_MONITOR | e),
           outcome(f"{robustness.PREFIX}uncertainty_0", monitor=S_MONITOR | e)]
    s_rows, e_rows = bound_claims.bound_rows(ctx_of(*res))
    assert [r["key"] for r in s_rows] == ["sine"] and [r["key"] for r in e_rows] == ["sine"]


def test_evaluate_gives_each_checks_verdict_with_or_without_a_context():
    for ctx in (None, ctx_of()):
        claims, sections, s_rows, e_rows = context.evaluate({}, False, checks=(shared_claims.hurwitz_m,), ctx=ctx)
        assert [c.verdict for c in claims] == [HOLDS] and sections == [] and s_rows == e_rows == []


@pytest.mark.parametrize("k,step,tail", [
    (10.0, 1e-3, "; the reaching and sampling conditions hold"), (4.0, 1e-3, "; but the reaching condition fails"),
    (10.0, 1.0, "; but the sampling condition fails"), (4.0, 1.0, "; but the reaching and sampling conditions fail")])
def test_analyze_verdict_names_the_conditions(k, step, tail):
    r = surface.analyze(1e4, 10.0, k=k, D=1.0, dmax=0.5, m_hat=0.5, P=10.0, step=step)
    assert r.verdict.endswith(tail)


def test_analyze_verdict_with_one_condition_checked():
    assert surface.analyze(1e4, 10.0, k=10.0, D=1.0, dmax=0.5, m_hat=0.5).verdict.endswith(
        "; the reaching condition holds")
    assert surface.analyze(1e4, 10.0).verdict.startswith("OK: M is Hurwitz")


@pytest.mark.parametrize("c1,c2,n_unstable", [(1.0, 1.0, 0), (-1.0, 1.0, 1), (1.0, -1.0, 2), (-1.0, -1.0, 1)])
def test_analyze_names_the_eigenvalues_with_nonnegative_real_part(c1, c2, n_unstable):
    r = surface.analyze(c1, c2)
    assert len(r.unstable_eigenvalues) == n_unstable and all(re >= 0.0 for re, _ in r.unstable_eigenvalues)
    if n_unstable:
        assert r.verdict.startswith("NOT HURWITZ: " + ("eigenvalues " if n_unstable > 1 else "eigenvalue "))
