"""Measuring the code: the benchmark (``swarmphys bench``) and the memory-flat soak
(``python -m swarmphys.tools.soak``)."""
