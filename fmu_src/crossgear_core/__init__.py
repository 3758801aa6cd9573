"""The CrossGearTrain numerical core: physics, integrator and statistics of the
cross-connected double helical gear train (docs/model.md §1-5). Free of any FMI or pythonfmu import;
shipped inside the FMU's resources and loaded by fmu_src/core_loader.py."""
