"""Analysis: stability of the error dynamics, the bounds on s and e1, metrics of a run."""
