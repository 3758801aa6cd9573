"""Co-simulation systems: one description (models/drivetrain/system.toml), two file formats.

    from harness import cosim
    system = cosim.load_system("models/drivetrain/system.toml", scenario="runup")
    fmus = cosim.build_system(system, "out/fmus")              # {component: FMU path}
    system = cosim.check_system(system, cosim.read_model_descriptions(fmus))
    cosim.write_ssp(system, fmus, "out/drivetrain.ssp")         # SSP 1.0 (ecospy, libcosim)
    cosim.write_osp(system, fmus, "out/osp")                    # OspSystemStructure.xml
    cosim.read_ssp("out/drivetrain.ssp") == system              # the round trip

system.py holds the description, checks.py its checks against the FMUs, ssp.py and osp.py the two writers; both write
from the same System, each checking it against the FMUs first.
"""
from harness.cosim.osp import OSP_FILE, write_osp
from harness.cosim.ssp import SSD_FILE, SspError, read_ssp, validate_ssd, write_ssp
from harness.cosim.system import (
    CROSSGEARTRAIN, KINDS, Component, Connection, FixedInput, Parameter, System,
    SystemDescriptionError, build_system, fmu_file_names, load_system, read_model_descriptions,
)
from harness.cosim.checks import check_system

__all__ = [
    "CROSSGEARTRAIN", "KINDS", "OSP_FILE", "SSD_FILE", "Component", "Connection", "FixedInput",
    "Parameter", "SspError", "System", "SystemDescriptionError", "build_system",
    "check_system", "fmu_file_names", "load_system", "read_model_descriptions", "read_ssp",
    "validate_ssd", "write_osp", "write_ssp",
]
