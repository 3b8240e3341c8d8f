"""Compiled kernels for the simulator's hot loops, one module per part.

Each kernel works on the simulator's numpy arrays in place, one pass over the drones, compiled
ahead of first use by numba and cached on disk beside its module. The arrays keep the
structure-of-arrays layout of the parts that call them: (3, N) per vector, C-contiguous.

Why compiled: at the sizes of a light show the numpy formulation of a step is a hundred or more
small array operations, and their call overhead (about a microsecond each), not the arithmetic,
sets the speed; a kernel does the same arithmetic in one pass. Each kernel has a test that
checks it against the numpy (or plain Python) formulation it replaces.
"""
