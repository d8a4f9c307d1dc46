"""Building the FMUs: component declarations, compilation, output paths."""
