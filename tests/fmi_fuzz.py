"""Random FMI call sequences against one FMU; run as a child process by
test_fmi_robustness.py so that a crash shows as an exit code, not a dead test run.

    python fmi_fuzz.py FMU_PATH SEED SEQUENCES
Prints the number of calls made and how many returned an error; exit 0 unless it crashed.
"""
import ctypes
import math
import random
import sys

from psmc_cosim.cosim.slave import FMUError, Slave

VALUES = [0.0, 1.0, -1.0, 1e300, -1e300, math.nan, math.inf, -math.inf, 1e-300, 3.0, 0.5]


def fuzz(path, seed, sequences):
    rng = random.Random(seed)
    calls = errors = 0
    for _ in range(sequences):
        slave = Slave(path, "fuzz")
        v2 = slave.version == 2
        n_vars = 40
        t = 0.0
        state = None
        for _ in range(rng.randint(1, 30)):
            op = rng.randrange(12)
            vrs = [rng.randrange(n_vars) for _ in range(rng.randint(0, 4))]
            try:
                calls += 1
                if op == 0:
                    slave.call("setReal" if v2 else "setFloat64", vrs, [rng.choice(VALUES) for _ in vrs])
                elif op == 1:
                    slave.call("setInteger" if v2 else "setInt32", vrs, [rng.randint(-3, 5) for _ in vrs])
                elif op == 2:
                    slave.call("getReal" if v2 else "getFloat64", vrs)
                elif op == 3:
                    slave.call("getInteger" if v2 else "getInt32", vrs)
                elif op == 4:
                    slave.initialize()
                elif op == 5:
                    slave.call("exitInitializationMode")
                elif op == 6:
                    h = rng.choice([1e-5, 1e-3, 0.0, -1e-3, math.nan, 1.0])
                    slave.call("doStep", rng.choice([t, t + 1e-3, -1.0]), h)
                    if h == h and h > 0:
                        t += h
                elif op == 7:
                    slave.call("terminate")
                elif op == 8:
                    slave.call("reset")
                    t = 0.0
                elif op == 9:
                    state = slave.call("getFMUstate" if v2 else "getFMUState")
                elif op == 10 and state is not None:
                    slave.call("setFMUstate" if v2 else "setFMUState", state)
                else:  # NULL arrays through the raw functions
                    f = slave.raw("fmi2GetReal" if v2 else "fmi3GetFloat64")
                    c = ctypes.c_void_p(slave.fmu.component)
                    args = (c, None, ctypes.c_size_t(3), None) + (() if v2 else (ctypes.c_size_t(3),))
                    if f(*args) > 1:
                        errors += 1
            except FMUError:
                errors += 1
        slave.free()
    return calls, errors


if __name__ == "__main__":
    calls, errors = fuzz(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
    print(calls, errors)
