"""Test helper shared by the FMU-state tests."""


def fmi_calls(version):
    """fmpy's method names for the FMU-state and variable calls of FMI ``version``."""
    if version == 2:
        return dict(get="getFMUstate", set="setFMUstate", free="freeFMUstate", ser="serializeFMUstate",
                    de="deSerializeFMUstate", set_real="setReal", get_real="getReal", set_int="setInteger")
    return dict(get="getFMUState", set="setFMUState", free="freeFMUState", ser="serializeFMUState",
                de="deserializeFMUState", set_real="setFloat64", get_real="getFloat64", set_int="setInt32")
