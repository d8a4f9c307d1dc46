"""Robots from a URDF: a serial chain's constants (model.py, read by urdf.py), its one RNEA and
CRBA over any scalar type (algorithms.py) recorded on tapes (tape.py, recordings.py). A recording
is the generated C (codegen_c.py) and, replayed, every number Python needs (dynamics.py; the
numeric API of a URDF spec, numeric_api.py). The import's spec
data, tube and default gains are `psmc_cosim.design`'s."""
