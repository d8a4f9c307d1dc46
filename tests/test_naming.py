"""plants.symbols: the one decision between a one-coordinate name or label and an n-DOF one."""
from psmc_cosim.plants.symbols import element, elements, indexed, label, wording
from psmc_cosim.sweep import columns


def test_one_coordinate_keeps_the_scalar_names():
    assert element("q", 0, 1) == "q" and element("q", 0, 1, "c") == "q"
    assert elements("max_e1", 3) == ["max_e1[1]", "max_e1[2]", "max_e1[3]"]
    assert element("qd", 1, 2, "c") == "qd_2"
    assert indexed("qd", "elbow", 2) == "qd[elbow]" and indexed("qd", "elbow", 1) == "qd"
    assert label(1, ("shoulder", "elbow")) == "q[2] (elbow)" and label(0, ("x",)) == "q"
    assert wording(1, "runs", "rows") == "runs" and wording(3, "runs", "rows") == "rows"


def test_columns_of_one_and_of_several_coordinates():
    assert columns.expand(("max_e1", "box_exit_time"), 1) == ("max_e1", "box_exit_time")
    assert columns.expand(("max_e1", "box_exit_time"), 2) == ("max_e1[1]", "max_e1[2]", "max_e1", "box_exit_time")
    assert columns.with_aggregates({"min_q": -1.0}, {"min_q"}, 1) == {"min_q": -1.0}
    assert columns.with_aggregates({"min_q[1]": -1.0, "min_q[2]": -3.0}, {"min_q"}, 2)["min_q"] == -3.0
    assert columns.box_exit_text(5, 2, ("shoulder", "elbow")) == "qd[elbow]" and columns.box_exit_text(2, 1) == "qd"
