"""Every component FMU of a System with its FMI cross-check files (export.py writes them with a
scenario's SSP and container).

``export_crosscheck`` writes, for each component, ``Model.fmu``, ``Model_ref.csv``,
``Model_in.csv`` (if it has connected inputs), ``Model_ref.opt`` and ``README.md`` in the
FMI cross-check layout ``fmus/<2.0|3.0>/cs/<platform>/psmc-cosim/<version>/<Model>/``.
The inputs are the System's signals from a master run; the reference result is the FMU
alone, simulated by ``fmpy.simulate_fmu`` with those inputs and its default parameters
(the cross-check rules have no way to pass other start values).
"""
from __future__ import annotations

import io
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import __version__
from .building.build import ensure_fmu
from .building.toolchain import PLATFORMS, native_platform
from .errors import ParameterError, check_number

if TYPE_CHECKING:
    from .cosim.system import System

TOOL = "psmc-cosim"   # the exporting tool's name: in the SSD and in the cross-check layout
CROSSCHECK_STOP = 0.02     # default cross-check horizon [s]: 2001 rows at h = 1e-5, every file < 1 MB
CROSSCHECK_MAX_BYTES = 1_000_000


def check_fmi_version(fmi_version: int) -> None:
    """ParameterError unless ``fmi_version`` is 2 or 3."""
    if fmi_version not in (2, 3):
        raise ParameterError(f"fmi version must be 2 or 3, got {fmi_version!r}")


def number_text(x: float) -> str:
    """A double as the shortest text that reads back to the same value."""
    return repr(float(x))


def crosscheck_model_dir(out_dir: str | Path, fmi_version: int, model: str) -> Path:
    """The folder of one model in the cross-check layout.

    Args:
        out_dir: The layout's top folder.
        fmi_version: 2 or 3.
        model: The model's name.

    Returns:
        ``out_dir/fmus/<FMI version>/cs/<platform>/psmc-cosim/<version>/<model>``, for this machine's platform.
    """
    return (Path(out_dir) / "fmus" / f"{fmi_version}.0" / "cs" / PLATFORMS[native_platform()].binary_dir(fmi_version) / TOOL / __version__
            / model)


def _csv_text(time, columns):
    """CSV in the cross-check style: quoted header, ``time`` first, full double precision."""
    out = io.StringIO()
    out.write(",".join(f'"{n}"' for n in ["time", *columns]) + "\n")
    data = np.column_stack([time, *columns.values()])
    np.savetxt(out, data, delimiter=",", fmt="%.17g")
    return out.getvalue()


def _opt_text(start, stop, step, rel_tol=1e-6):
    """The ``_ref.opt`` file; RelTol is required by the rules, unused by these fixed-step FMUs."""
    return "".join(f"{key}, {number_text(value)}\n" for key, value in
                   (("StartTime", start), ("StopTime", stop), ("StepSize", step), ("RelTol", rel_tol)))


def _inputs(system, inst, frame):
    """{input name: column of ``frame``} for each connected input of ``inst``."""
    into = {dst.partition(".")[2]: src for src, dst in system.connections if dst.partition(".")[0] == inst}
    return {v.name: frame[into[v.name]].to_numpy() for v in system.component(inst).of("input") if v.name in into}


def _structured(time, columns, comp=None):
    """fmpy's input array of ``columns`` {element name: values}; with ``comp`` (FMI 3) one field
    per array, its elements (every one connected, in slot order) as a sub-array."""
    fields, arrays = {}, set()
    for n, values in columns.items():
        var = comp.variable(n) if comp is not None else None
        base = var.base if var is not None else n
        fields.setdefault(base, []).append(values)
        if var is not None and var.dims:
            arrays.add(base)
    arr = np.zeros(len(time), dtype=[("time", np.float64)] + [
        (b, np.float64, (len(v),)) if b in arrays else (b, np.float64) for b, v in fields.items()])
    arr["time"] = time
    for b, values in fields.items():
        arr[b] = np.column_stack(values) if b in arrays else values[0]
    return arr


def _output(result, comp, var, fmi_version):
    """The column of output ``var`` in fmpy's ``result``: FMI 3 records an array as one field."""
    if fmi_version == 2 or not var.dims:
        return result[var.name]
    k = [e.name for e in comp.array(var.base)].index(var.name)
    return result[var.base].reshape(len(result), -1)[:, k]


def export_crosscheck(system: System, out_dir: str | Path, fmi_version: int = 2, step: float = 1e-5, stop: float = CROSSCHECK_STOP,
                      master: str = "gauss-seidel", fmu_dir: str | Path | None = None, source: str = "the System") -> dict[str, Path]:
    """Write the cross-check files of every component of ``system`` (the module docstring): each FMU's inputs are
    columns of a ``master`` run of ``system``; its ``_ref.csv``, the FMU alone with its defaults and those inputs.

    Args:
        system: The `cosim.system.System`, one instance per component.
        out_dir: The layout's top folder.
        fmi_version: 2 or 3.
        step: The communication step and output interval (s).
        stop: The runs' horizon (s), from 0.
        master: The master run's semantics (``gauss-seidel`` or ``jacobi``).
        fmu_dir: The FMUs' folder (None: the default build folder).
        source: What the READMEs name as the inputs' source.

    Returns:
        {model name: its folder}.

    Raises:
        ParameterError: A bad version, step or stop; two instances of one component; a file over 1 MB (none written).
    """
    from fmpy import simulate_fmu

    from .cosim.master import simulate

    check_fmi_version(fmi_version)
    step, stop = check_number("step", step, minimum=0.0), check_number("stop", stop, minimum=0.0)
    models = list(system.instances.values())
    if len(set(models)) != len(models):
        raise ParameterError("two instances of one component: the cross-check has one folder per FMU")
    frame = simulate(system, stop=stop, step=step, fmi_version=fmi_version, master=master, fmu_dir=fmu_dir)
    time = frame.index.to_numpy()
    texts, fmus = {}, {}
    for inst, model in system.instances.items():
        comp = system.component(inst)
        fmus[model] = ensure_fmu(model, fmi_version, fmu_dir)
        inputs = _inputs(system, inst, frame)
        signals = _structured(time, inputs, comp if fmi_version == 3 else None) if inputs else None
        result = simulate_fmu(str(fmus[model]), start_time=0.0, stop_time=stop, step_size=step,
                              output_interval=step, input=signals, fmi_call_logger=None)
        outputs = {v.name: _output(result, comp, v, fmi_version) for v in comp.of("output")}
        files = {f"{model}_ref.csv": _csv_text(result["time"], outputs),
                 f"{model}_ref.opt": _opt_text(0.0, stop, step)}
        if inputs:
            files[f"{model}_in.csv"] = _csv_text(time, inputs)
        files["README.md"] = _readme(system, inst, fmi_version, step, stop, master, source, inputs)
        for fname, text in files.items():
            if len(text) > CROSSCHECK_MAX_BYTES:
                raise ParameterError(f"{model}/{fname} would be {len(text) / 1e6:.2f} MB, over the cross-check "
                                     f"rules' 1 MB: shorten the run (stop = {stop:g} s at step {step:g} s)")
        texts[model] = files
    dirs = {}
    for model, files in texts.items():
        d = crosscheck_model_dir(out_dir, fmi_version, model)
        d.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(fmus[model], d / f"{model}.fmu")
        for fname, text in files.items():
            (d / fname).write_text(text)
        dirs[model] = d
    return dirs


def _readme(system, inst, fmi_version, step, stop, master, source, inputs):
    comp = system.component(inst)
    model = comp.name
    into = {dst.partition(".")[2]: src for src, dst in system.connections if dst.partition(".")[0] == inst}
    lines = [f"# {model}: FMI {fmi_version}.0 co-simulation FMU exported by {TOOL} {__version__}", "",
             f"{comp.description}.", "",
             f"`{model}_ref.csv`: `fmpy.simulate_fmu` of `{model}.fmu` alone with its default start values, "
             f"from 0 to {stop:g} s, communication step = output interval = {step:g} s (`{model}_ref.opt`), "
             "every output."]
    if inputs:
        lines += ["", f"`{model}_in.csv`: its inputs, taken from a {master} co-simulation of {source} "
                      f"(instance `{inst}`) at the same step; at each communication point the FMU gets "
                      "the value at that time:", ""]
        lines += [f"- `{name}` = `{into[name]}`" for name in inputs]
        inputs_of = {v.name for v in comp.of("input")}
        feedthrough = [v.name for v in comp.of("output") if inputs_of & set(v.depends)]
        if feedthrough:
            lines += ["", "fmpy records each row right after the step that ends at its time, before the inputs of "
                          "that time are set: the outputs with direct feedthrough ("
                          + ", ".join(f"`{n}`" for n in feedthrough)
                          + ") at t_k are computed from the inputs at t_(k-1) (the first row from those at 0)."]
    else:
        lines += ["", "The FMU has no inputs."]
    changed = {n: v for n, v in system.parameters.get(inst, {}).items() if v != comp.variable(n).start}
    if changed:
        lines += ["", f"In that co-simulation `{inst}` had the parameters "
                      + ", ".join(f"{n} = {v!r}" for n, v in changed.items())
                      + "; the reference result uses the FMU's defaults (the cross-check rules set no start values)."]
    return "\n".join(lines) + "\n"
