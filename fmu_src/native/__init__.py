"""The gear train's numerical core in C: the same operations as fmu_src/crossgear_core, for the
native FMU (no Python inside) and for any process that loads the shared library."""
