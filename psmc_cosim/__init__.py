"""psmc-cosim: the proxy-based sliding mode controller of Ding et al. as FMUs, co-simulated with fmpy."""

__version__ = "0.1.0"
