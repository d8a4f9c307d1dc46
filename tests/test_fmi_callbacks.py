"""An FMI 2 instance keeps its own copy of the host's callbacks: a host may pass a struct that
does not outlive fmi2Instantiate (fmpy's container FMU does), and an error logged later must
still reach the logger, not freed memory."""
import ctypes

from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from psmc_cosim.building.toolchain import native_platform

SUFFIX = {"x86_64-linux": ("linux64", ".so")}


def test_fmi2_logger_still_reached_after_the_host_struct_is_gone(fmu_paths, tmp_path):
    path = fmu_paths["Plant", 2]
    md = read_model_description(path)
    folder, suffix = SUFFIX[native_platform()]
    root = extract(path, str(tmp_path / "x"))
    lib = ctypes.CDLL(f"{root}/binaries/{folder}/{md.coSimulation.modelIdentifier}{suffix}")
    messages = []
    logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: messages.append(message.decode()))
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(fmi2CallbackFunctions), ctypes.c_int, ctypes.c_int]
    c = lib.fmi2Instantiate(b"plant", 1, md.guid.encode(), b"", ctypes.byref(callbacks), 0, 0)
    assert c
    ctypes.memset(ctypes.byref(callbacks), 0, ctypes.sizeof(callbacks))  # the host's struct is gone
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert lib.fmi2DoStep(c, 0.0, 1e-5, 1) == 3  # fmi2Error: not initialized
    assert messages and "fmi2DoStep" in messages[-1]
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance(c)
