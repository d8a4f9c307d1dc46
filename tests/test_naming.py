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


def test_the_texts_of_per_coordinate_details():
    from psmc_cosim.plants.symbols import listed, prefix

    assert prefix(1, ("shoulder", "elbow")) == "q[2] (elbow): " and prefix(0, ("q",)) == ""
    assert listed(["0.5"]) == "0.5" and listed(["0.5", "-1"]) == "[0.5, -1]"
    assert element("u", 1, 3, "plain") == "u2" and element("u", 0, 1, "plain") == "u"


def test_condition_names_and_rows_for_one_and_several_coordinates():
    from psmc_cosim.verdicts.plant_conditions import coordinate_rows, keys, name, quantity

    assert keys(1) == ("sign", "b_hat", "dfhat1_dx4", "reaching", "sampling")
    assert keys(3, drop=("b_hat",)) == ("sign", "dfhat1_dx4", "conditioning", "reaching", "sampling")
    assert name("sampling", 1) == "sampling: h <= D/P" and name("sampling", 2) == "sampling: h <= D_i/P_i"
    assert name("conditioning", 2, limit=1e8) == "B̂ well conditioned: cond(B̂) <= 1e+08"
    assert quantity("b_hat", 1) == "b̂" and quantity("b_hat", 2) == "det B̂"
    assert coordinate_rows(1, iter([{"coordinate": "x"}])) == () and len(coordinate_rows(2, [{}, {}])) == 2


def test_sized_names_and_a_registry_load_as_registered():
    from dataclasses import replace

    from psmc_cosim.building.registry import Registry, builtin
    from psmc_cosim.building.sizing import sized, sized_name

    assert sized_name("Monitor", 1) == "Monitor" and sized_name("Monitor", 3) == "Monitor3"
    registry = Registry()
    two = replace(sized(builtin("Plant"), 2), name="TwoPlant")
    registry.register(two)
    assert registry.load("TwoPlant") is two            # n not given: the component as registered
    assert registry.load("TwoPlant", n=1).n == 1 and registry.load("TwoPlant", n=2) is two
    assert registry.load("Reference") is builtin("Reference") and registry.load("Reference", n=1) is builtin("Reference")
    assert registry.load("Reference2").n == 2
