"""The FMI interfaces a component declares (``interfaces`` and ``[model_exchange]`` of its
component.toml): co-simulation always, Model Exchange as an option, both in one FMU.

    interfaces = ["cs", "me"]
    [model_exchange]
    states = [["q", "qd"], ["qd", "qdd"]]        # each continuous state and its derivative
    event_indicators = ["z_loss_start", ...]      # variables in consecutive slots

The continuous state vector x is the states' elements in turn (q_1..q_n, qd_1..qd_n); the
event indicators z the named variables' elements in turn (config.h: N_STATES, N_EVENT_INDICATORS).
"""
from __future__ import annotations


def _names(path, me, key, pairs):
    value = me.get(key, [])
    ok = isinstance(value, list) and value and all(
        (isinstance(x, list) and len(x) == 2 and all(isinstance(e, str) for e in x)) if pairs else isinstance(x, str)
        for x in value)
    if not ok and (value or key == "states"):
        shape = "[state, derivative] pairs" if pairs else "variable names"
        raise ValueError(f"{path}: model_exchange.{key} must be a non-empty list of {shape}, got {value!r}")
    return value


def interfaces(path, data, names):
    """{interfaces, me_states, event_indicators} of declaration ``data`` (its variables' ``names``),
    or ValueError naming the file and the key."""
    declared = data.get("interfaces", ["cs"])
    if declared not in (["cs"], ["cs", "me"]):
        raise ValueError(f"{path}: interfaces must be [\"cs\"] or [\"cs\", \"me\"], got {declared!r}")
    me = data.get("model_exchange")
    if ("me" in declared) != (me is not None):
        raise ValueError(f"{path}: interfaces = [\"cs\", \"me\"] and a [model_exchange] table go together")
    if me is None:
        return dict(interfaces=tuple(declared), me_states=(), event_indicators=())
    states = _names(path, me, "states", pairs=True)
    indicators = _names(path, me, "event_indicators", pairs=False)
    unknown = sorted({n for p in states for n in p} | set(indicators) - set(names))
    unknown = [n for n in unknown if n not in names]
    if unknown:
        raise ValueError(f"{path}: model_exchange names unknown variables {unknown}")
    return dict(interfaces=tuple(declared), me_states=tuple(tuple(p) for p in states),
                event_indicators=tuple(indicators))
