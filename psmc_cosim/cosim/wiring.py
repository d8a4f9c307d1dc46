"""How the master moves values between instances: the value references an instance's outputs
are read with and the calls that set its inputs, for FMI 2 (one value reference per scalar
and per array element) and FMI 3 (an array is one variable: its first element's value
reference stands for all its elements, and a get or set moves them all).

The outputs of every instance sit in one row of doubles (one column per element). An input
call reads a run of consecutive columns. In FMI 3 an input array is set whole: when its
elements come from consecutive columns the call reads the row directly; otherwise (sources
elsewhere in the row, or elements left unconnected, which keep their start value) its values
are first gathered into a buffer of their own.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np


def vr_array(vrs):
    return (ctypes.c_uint32 * len(vrs))(*vrs)


def output_refs(component, version):
    """(value references, number of values) of a get of every output of ``component``: FMI 2
    every element's, FMI 3 every output variable's first element's (its elements follow)."""
    outputs = component.of("output")
    if version == 2:
        return vr_array([v.vr for v in outputs]), len(outputs)
    return vr_array([v.vr for v in outputs if not any(i != 1 for i in v.index)]), len(outputs)


def array_values(component, values):
    """FMI 3 sets of ``values`` {element name: value}: [(first vr, [every element's value], type)],
    the elements not in ``values`` at their start value (an array is set whole)."""
    out = []
    for base in dict.fromkeys(component.variable(name).base for name in values):
        elements = component.array(base)
        out.append((elements[0].vr, [values.get(e.name, e.start) for e in elements], elements[0].type))
    return out


@dataclass
class Run:
    """One set call: value references, the values' buffer (a view into the row, or a buffer of
    its own filled by ``gather``), their number, and the gather (None: none needed)."""
    vr: ctypes.Array
    buf: ctypes.Array
    n_values: int
    gather: tuple | None = None   # (buffer as numpy, its indices, the row's columns)


def _group(items):
    """``items`` [(column, ...)] sorted by column, cut where the columns stop being consecutive."""
    groups = []
    for item in items:
        if groups and item[0] == groups[-1][-1][0] + 1:
            groups[-1].append(item)
        else:
            groups.append([item])
    return groups


def input_runs(component, wires, row, version):
    """The set calls of an instance's inputs; ``wires`` [(row column, input element)] sorted by
    column. FMI 2: one call per run of consecutive columns. FMI 3: one call per run of whole
    input arrays fed by consecutive columns, one call with a gather for each other array."""
    if version == 2:
        return [Run(vr_array([v.vr for _, v in g]), (ctypes.c_double * len(g)).from_buffer(row, 8 * g[0][0]), len(g))
                for g in _group(wires)]
    column = {v.name: col for col, v in wires}
    direct, gathered = [], []
    for base in dict.fromkeys(v.base for _, v in sorted(wires, key=lambda w: w[1].vr)):
        elements = component.array(base)
        cols = [column.get(e.name) for e in elements]
        if None not in cols and cols == list(range(cols[0], cols[0] + len(cols))):
            direct.append((cols[0], elements))
        else:
            gathered.append((elements, cols))
    runs = []
    for g in _group_arrays(sorted(direct, key=lambda d: d[0])):
        n = sum(len(els) for _, els in g)
        runs.append(Run(vr_array([els[0].vr for _, els in g]), (ctypes.c_double * n).from_buffer(row, 8 * g[0][0]), n))
    for elements, cols in gathered:
        buf = (ctypes.c_double * len(elements))(*[e.start for e in elements])
        index = np.array([i for i, c in enumerate(cols) if c is not None], dtype=np.intp)
        source = np.array([c for c in cols if c is not None], dtype=np.intp)
        runs.append(Run(vr_array([elements[0].vr]), buf, len(elements), (np.frombuffer(buf), index, source)))
    return runs


def _group_arrays(direct):
    """Direct arrays [(first column, elements)] cut where the next one's columns do not follow."""
    groups = []
    for col, els in direct:
        if groups and col == groups[-1][-1][0] + len(groups[-1][-1][1]):
            groups[-1].append((col, els))
        else:
            groups.append([(col, els)])
    return groups


def gather(buffer, index, row, source):
    """Copy the row's ``source`` columns into ``buffer[index]``; 0 (an OK status for the loop)."""
    buffer[index] = row[source]
    return 0
