"""Compilation options shared by every kernel of the core: JIT = dict(cache=..., error_model=...).

cache: numba keys a cached function by its own source file's timestamp only: when an inlined
callee in another file changes, the caller's stale machine code is still loaded. So caching
is on only when core_loader has imported the package under its content-hash name
(crossgear_core_<hash>), where any change to any file gives a new package and a new cache.
A plain import from the source tree compiles afresh.

error_model "numpy": a float division by zero gives inf or nan, which the integrator's
finiteness test turns into its NOT_FINITE result, instead of raising. Python's model puts a
test and a raise path behind every division, and a raise path inside inlined code keeps
numba from pruning the reference counts of the arrays passed in: error_norm() took 110 ns
per call with it, 63 ns without.

Two rules keep the inlined hot code free of reference counting (numba increfs every array an
inlined function receives and can drop the pair only when the code between is simple):
  - no array views made inside the integrator's loop (K[row], Q[:, m]): pass the array and
    the row, or copy the few values;
  - inlined helpers that take arrays are straight-line code and loops; decisions are taken in
    helpers that take scalars, or in advance() itself.
Measured on the force rates: 90 ns per call with one branching helper that took arrays,
11 ns without.
"""
CACHE = (__package__ or "").startswith("crossgear_core_")
JIT = dict(cache=CACHE, error_model="numpy")
