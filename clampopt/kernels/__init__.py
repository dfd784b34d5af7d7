"""Compiled numeric kernels of clampopt, one module per kernel family.

Every ``numba.njit`` function of the package lives here, next to a plain numpy/python
reference implementation of the same formula (``*_reference``) that ``tests/test_kernels.py``
compares it with. Arguments travel as small typed bundles (``typing.NamedTuple`` of arrays
and scalars, which numba accepts in nopython mode and caches on disk like plain arguments).

* :mod:`clampopt.kernels.contact`: inverse of the Hertz-in-series normal law.
* :mod:`clampopt.kernels.statics`: the log-barrier Newton solver of the static problem.
* :mod:`clampopt.kernels.cutting`: the milling force on the tool.
* :mod:`clampopt.kernels.timedomain`: the linear time-domain integrator of a pass.
* :mod:`clampopt.kernels.nonlinear`: the nonlinear contact forces and their integrator.
* :mod:`clampopt.kernels.restraint`: the branch-and-bound minimum load factor over the facets,
  and the warm-started simplex of the restraint LP per instant (many clamps).
* :mod:`clampopt.kernels.chatter`: matrix exponential, the monodromy matrices of the
  zeroth-order semi-discretisation and of the full discretisation.

Numba's on-disk cache (``cache=True``) is keyed on the source file of each compiled
function only: a kernel that calls one in another module (``timedomain`` calls
``cutting.tool_force``, ``nonlinear`` calls ``contact.series_force``) keeps its cached
machine code when only the callee's file changes. After editing a kernel, delete the
caches (``find clampopt -name '*.nb[ic]' -delete``).

Bundles reach numba from python as plain tuples where a kernel is called often
(:func:`clampopt.kernels.statics.call_barrier_solve`,
:func:`clampopt.kernels.restraint.call_bounded_min_ratio`): numba's dispatcher types a
plain tuple of arrays from its fingerprint cache (~1 us a call) but a NamedTuple through
python ``typeof`` (~10 us).
"""
