"""Robots from a URDF: a serial chain's Model (model.py, urdf.py), its dynamics in numpy
(rnea.py, crba.py), C for the FMUs (codegen_c.py) and the plant-spec data (spec_writer.py)."""
