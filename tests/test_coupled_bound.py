"""The sampled-data bound's per-step perturbation W_i for several coordinates
(analysis.bounds.coupled_step_perturbation) and its use in the report's bound rows
(report.bound_claims.s_bound_rows with the entrywise suprema of |B̂|): hand-worked numbers of a
2-coordinate case where the stiff joint 1 couples into joint 2, so that the per-coordinate
formula (joint 2's own P, sup |ẋ4| and row sum of |B̂|) is below the coupled one. No co-simulation."""
import math

import pytest

from psmc_cosim.analysis import bounds
from psmc_cosim.report import bound_claims
from psmc_cosim.report.records import Outcome

H = 0.01
B_ABS = [[1.0, 0.5], [0.25, 2.0]]
P, D, ACC, SLIP, QDD = [10.0, 1.0], [2.0, 1.0], [3.0, 5.0], [0.1, 0.2], [6.0, 7.0]
# joint 2 (i = 1), sup_gd = 2, g = 3, c1 = 4:
#   sum_j B_2j P_j acc_j = 0.25*30 + 2*5 = 17.5
#   B (D acc + P slip) = B [7, 5.2] = [9.6, 12.15] -> 3 * 12.15 = 36.45
#   c1 qdd_2 = 28;  sum_j B_2j P_j qdd_j = 0.25*60 + 2*7 = 29
#   W_2 = 0.01*2 + 0.01^2/2 * (17.5 + 36.45 + 28 + 29) = 0.02 + 5e-5 * 110.95
W2 = 0.0255475
# joint 2's own numbers with its row sum 2.25: 0.02 + 5e-5 * ((2.25 + 3*2.25)*5 + 3*2.25*0.2 + (4 + 2.25)*7)
W2_OWN = 0.024505


def test_coupled_w_reads_the_other_joints_through_b_hat():
    assert bounds.coupled_step_perturbation(H, 1, 2.0, 3.0, 4.0, B_ABS, P, D, ACC, SLIP, QDD) == pytest.approx(W2, rel=1e-12)
    own = bounds.step_perturbation(H, 2.0, 3.0, P[1], D[1], 4.0, 2.25, ACC[1], SLIP[1], QDD[1])
    assert own == pytest.approx(W2_OWN, rel=1e-12) and own < W2


def test_coupled_w_of_one_coordinate_is_the_scalar_w():
    # 1e-3*3 + 1e-6/2 * ((1e4*0.5 + 9*2*0.5)*20 + 9*1e4*0.5*1e-3 + (2500 + 1e4*0.5)*7)
    #   = 0.003 + 5e-7 * (100180 + 45 + 52500)
    expected = 0.003 + 5e-7 * 152725.0
    assert bounds.step_perturbation(1e-3, 3.0, 9.0, 1e4, 2.0, 2500.0, 0.5, 20.0, 1e-3, 7.0) == pytest.approx(expected, rel=1e-12)
    assert bounds.coupled_step_perturbation(1e-3, 0, 3.0, 9.0, 2500.0, [[0.5]], [1e4], [2.0], [20.0], [1e-3], [7.0]) == \
        pytest.approx(expected, rel=1e-12)


class FakeRun:
    key, controller, step = "sine", "PSMC", H

    def system(self, quick=False):
        return {"controller.k": [50.0, 50.0], "controller.lambda": [10.0, 10.0], "controller.P": P, "controller.D": D,
                "controller.c1": [1.0, 4.0]}


def test_the_report_row_of_joint_2_takes_the_coupled_w():
    monitor = {"reaching_time[1]": 0.1, "reaching_time[2]": 0.1, "sup_gd[2]": 2.0, "sup_g[2]": 3.0, "sup_d[2]": 0.5,
               "max_dfhat1_dx2[2]": -1.0, "sup_s[2]": 0.6, "sup_w[2]": 0.01}
    for j in range(2):
        monitor |= {f"sup_acc[{j + 1}]": ACC[j], f"sup_slip[{j + 1}]": SLIP[j], f"sup_qdd[{j + 1}]": QDD[j]}
    o = Outcome(FakeRun(), None, None, monitor=monitor)
    row = bound_claims.s_bound_rows(o, False, 2.25, 1, 2, "sine (elbow)", B_ABS)
    assert row["W"] == pytest.approx(W2, rel=1e-12)
    # k h = 0.5 > W: B = k h + W
    assert row["sampled"] == pytest.approx(0.5 + W2, rel=1e-12) and row["holds"] is False   # 0.6 > 0.5255
    without = bound_claims.s_bound_rows(o, False, 2.25, 1, 2, "sine (elbow)")
    assert without["W"] == pytest.approx(W2_OWN, rel=1e-12) and math.isfinite(without["sampled"])
