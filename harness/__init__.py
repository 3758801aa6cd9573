"""CrossGearTrain's harness: experiments on the FMU through FMI, and their verification.

A plain functional API for scripts, in fmpy's manner (docs/model.md describes the model):

    import harness
    fmu = harness.build_fmu("models/baseline.toml", "out")          # out/CrossGearTrain.fmu
    rows = harness.sweep(fmu, direction="both", settings=harness.protocol_set())
    grid, plans, protocol = harness.load_protocol(names=["backlash"])
    studies = harness.run_studies(plans, fmu, grid, workers=2)
    points = harness.powerflow(fmu, [550.0, 1650.0], start_values=protocol)
    states = harness.state_points(fmu, start_values=protocol)
    diagram = harness.bifurcation(fmu, start_values=protocol)
    report = harness.run_verify(fmu, "quick", model_values=protocol)
    record = harness.reproduce("out/reproduce", quick=True)

Every experiment walks FMU instances with the continuation engine (harness.engine: walk,
Stop, Window, Point) and, when it fails, raises harness.PartialResult carrying what it
finished. Files, figures and the report are written by harness.output and harness.report;
the command line (harness.cli) sits on top. The README's "Layout" section draws the layers.
"""
from harness.build import build_fmu
from harness.engine import PartialResult, Point, Stop, Window, walk
from harness.experiments.bifurcation import bifurcation
from harness.experiments.powerflow import powerflow
from harness.experiments.state_point import state_points
from harness.experiments.study import run_studies
from harness.experiments.sweep import sweep
from harness.fmi import FMUError
from harness.protocol import frequencies, load_protocol, parse_settings, protocol_set
from harness.reproduce import reproduce
from harness.verification.run import run_verify

__all__ = ["FMUError", "PartialResult", "Point", "Stop", "Window", "bifurcation", "build_fmu",
           "frequencies", "load_protocol", "parse_settings", "powerflow", "protocol_set",
           "reproduce", "run_studies", "run_verify", "state_points", "sweep", "walk"]
