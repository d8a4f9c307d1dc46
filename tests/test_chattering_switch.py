"""The chattering claim's two measures (report.plant_claims.chattering_verdict): with q_d removed on the
every-step stretch when the reference's own chattering index is at least REFERENCE_SHARE of the Monitor's
C(q), else the Monitor's C(p), C(q) over the run. The expected indices are worked out by hand below."""
import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from psmc_cosim.cosim import scenarios
from psmc_cosim.report import plant_claims
from psmc_cosim.report.plotted import STEADY
from psmc_cosim.report.records import FAILS, HOLDS

H, A, F = 1e-3, 0.3, 0.5          # the step (s), the sine's amplitude (rad) and frequency (Hz)
SWITCH = 1e-3                     # the proxy's alternation about q_d (rad), one sign per step


def residual_index():
    """C(q_d) of A sin(2 pi F t) after a centred moving average over W (100 steps of the paper's
    step scaled to H): 4 A F (1 - sinc(pi F W)), with W rounded to an odd number of steps as the
    index does."""
    steps = round(1e-3 * H / scenarios.PAPER_STEP / H)
    steps += 1 - steps % 2
    x = math.pi * F * steps * H
    return 4 * A * F * (1 - math.sin(x) / x)


def outcome(monitor_c_q):
    t = np.arange(0.0, 4.0 + H / 2, H)
    q_d = A * np.sin(2 * math.pi * F * t)
    frame = pd.DataFrame({"controller.p": q_d + SWITCH * (-1.0) ** np.arange(t.size), "plant.q": q_d,
                          "reference.q_d": q_d}, index=t)
    monitor = {"chattering_p": 5 * monitor_c_q, "chattering_q": monitor_c_q, "max_error": 1e-3}
    return SimpleNamespace(windows=[(STEADY, frame)], step=H, monitor=monitor)


CTX = SimpleNamespace(spec=None)


def test_the_hand_worked_residual_matches_the_stretch():
    c = plant_claims.stretch_chattering(outcome(1.0), 1)[0][0]
    assert c[2] == pytest.approx(residual_index(), rel=0.05)
    assert c[0] == pytest.approx(2 * SWITCH / H, rel=0.01) and c[1] == 0.0


def test_a_negligible_reference_leaves_the_monitors_numbers():
    # C(q_d) is 0.05 of the Monitor's C(q): the Monitor's C(p) = 5 C(q) < 10 C(q) decides, and fails
    verdict, number, stretch = plant_claims.chattering_verdict(CTX, outcome(residual_index() / 0.05), 1, ["rad"])
    assert stretch is None and verdict == FAILS and "q_d removed" not in number


def test_a_reference_of_the_monitors_size_is_removed():
    # C(q_d) is 0.2 of the Monitor's C(q): the stretch's C(p - q_d) = 2 > 10 C(q - q_d) = 0 decides (the Monitor's 5 C(q) would fail)
    verdict, number, stretch = plant_claims.chattering_verdict(CTX, outcome(residual_index() / 0.2), 1, ["rad"])
    assert stretch is not None and verdict == HOLDS and "q_d removed" in number
