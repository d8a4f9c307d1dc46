"""Co-simulation: systems, scenarios, the fmpy master, container FMUs, results."""
