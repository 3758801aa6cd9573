"""CrossGearTrain's harness: experiments on the FMU through FMI, and their verification.

A plain functional API for scripts, in fmpy's manner (docs/model.md describes the model):

    import harness
    fmu = harness.build_fmu("models/baseline.toml", "out")          # out/CrossGearTrain.fmu
    rows = harness.sweep(fmu, direction="both", settings=harness.protocol_set())
    grid, plans, protocol = harness.load_protocol(names=["backlash"])
    studies = harness.run_studies(plans, fmu, grid, workers=2)
    flow = harness.powerflow(fmu, [550.0, 1650.0], start_values=protocol)  # PowerflowResult
    states = harness.state_points(fmu, start_values=protocol)              # NonlinearResult
    diagram = harness.bifurcation(fmu, start_values=protocol)              # BifurcationResult
    branches = harness.orbits(fmu, values=protocol, max_period=2)   # periodic orbits
    report = harness.run_verify(fmu, "quick", model_values=protocol)
    record = harness.reproduce("out/reproduce", quick=True)

Every experiment walks FMU instances with the continuation engine (harness.engine: walk,
Stop, Window, Point) and, when it fails, raises harness.PartialResult carrying what it
finished. Files, figures and the report are written by harness.output and harness.report;
the command line (harness.cli) sits on top. docs/architecture.md says what may import what.
"""
from importlib import import_module

# name -> the module that defines it
_API = {
    "build_fmu": "harness.build",
    "PartialResult": "harness.engine", "Point": "harness.engine", "Stop": "harness.engine",
    "Window": "harness.engine", "walk": "harness.engine",
    "bifurcation": "harness.experiments.bifurcation",
    "BifurcationBranch": "harness.experiments.bifurcation",
    "BifurcationResult": "harness.experiments.bifurcation",
    "orbits": "harness.experiments.orbits", "periodic_orbit": "harness.experiments.orbits",
    "shooting_map": "harness.experiments.orbits",
    "powerflow": "harness.experiments.powerflow",
    "PowerflowPoint": "harness.experiments.powerflow",
    "PowerflowResult": "harness.experiments.powerflow",
    "state_points": "harness.experiments.state_point",
    "StatePoint": "harness.experiments.state_point",
    "NonlinearResult": "harness.experiments.state_point",
    "run_studies": "harness.experiments.study",
    "sweep": "harness.experiments.sweep",
    "FMUError": "harness.fmi",
    "frequencies": "harness.protocol", "load_protocol": "harness.protocol",
    "parse_settings": "harness.protocol", "protocol_set": "harness.protocol",
    "reproduce": "harness.reproduction",
    "run_verify": "harness.verification.run",
}
__all__ = sorted(_API)


def __getattr__(name: str):
    # Loaded on first use (PEP 562), so that `import harness.fmi` in an FMU master or a
    # worker does not pay for scipy and matplotlib (1 s) it never uses.
    if name in _API:
        return getattr(import_module(_API[name]), name)
    raise AttributeError(f"module 'harness' has no attribute {name!r}")


def __dir__():
    return __all__
