"""The per-box split rule (intervals.splits, maximize(split="excess")): the axis chosen is the box's
largest share, and the bound stays rigorous."""
import numpy as np
import pytest

from psmc_cosim import intervals as iv
from psmc_cosim.errors import ParameterError
from psmc_cosim.intervals import splits


def test_axes_picks_the_largest_share_per_box():
    blo, bhi = np.zeros((3, 3)), np.ones((3, 3))
    shares = np.array([[0.1, 0.7, 0.2], [0.0, 0.0, 0.0], [np.inf, 0.1, 0.2]])
    weight = np.array([1.0, 1.0, 2.0])        # the fallback: the weighted widest axis, 2
    assert list(splits.axes(blo, bhi, np.ones(3), weight, shares)) == [1, 2, 2]
    bhi[0, 1] = 0.0                              # a point axis is never chosen, whatever its share
    assert splits.axes(blo, bhi, np.ones(3), weight, shares)[0] == 2


def test_maximize_excess_splits_along_the_reported_axis_and_stays_rigorous():
    # g(x, y) = x·(1 − x) + y/10 on [0, 1]²: the natural form of x(1−x) is loose along x only
    # (x − x² over [a, b]: width grows with b − a), so its share is put on x; the sup is 1/4 + 1/10.
    seen = []

    def enclose(lo, hi):
        x, y = iv.Interval(lo[:, 0], hi[:, 0]), iv.Interval(lo[:, 1], hi[:, 1])
        value = x * (1.0 - x) + y * 0.1
        shares = np.stack([(hi[:, 0] - lo[:, 0]) ** 2, np.zeros(len(lo))], axis=1)
        seen.append(hi - lo)
        return value, shares

    b = iv.maximize(enclose, [0.0, 0.0], [1.0, 1.0], budget=5.0, rtol=1e-4, split="excess")
    assert 0.35 <= b.bound <= 0.35 * (1 + 2e-4)
    assert b.estimate <= 0.35 + 1e-12
    widths = np.vstack(seen)
    boxes = widths[np.all(widths > 0, axis=1)]    # not the point evaluations nor the overshoot probes (thin boxes)
    assert boxes[:, 0].min() < 1 / 64             # x cut many times
    assert np.all(boxes[:, 1] == 1.0)             # y (share 0, the wider axis once x is cut) never
    m = iv.minimize(enclose, [0.0, 0.0], [1.0, 1.0], budget=5.0, rtol=1e-4, split="excess")
    assert m.bound <= 0.0 <= m.bound + 1e-3     # inf = 0 at x = 0 or 1, y = 0


def test_split_rule_checked():
    with pytest.raises(ParameterError, match="split"):
        iv.maximize(lambda lo, hi: iv.Interval(lo[:, 0], hi[:, 0]), [0.0], [1.0], split="widest")
