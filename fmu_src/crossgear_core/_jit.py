"""Whether numba may cache compiled kernels on disk.

numba keys a cached function by its own source file's timestamp only: when an inlined callee
in another file changes, the caller's stale machine code is still loaded. So caching is on
only when core_loader has imported the package under its content-hash name
(crossgear_core_<hash>), where any change to any file gives a new package and a new cache.
A plain import from the source tree compiles afresh.
"""
CACHE = (__package__ or "").startswith("crossgear_core_")
