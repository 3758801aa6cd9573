"""Load the numerical core for tests the way the FMU does: through core_loader, from the
content-addressed cache (so the compiled kernels are cached and never stale)."""
import importlib
from pathlib import Path

from fmu_src.core_loader import load_core

CORE_SOURCE = Path(__file__).resolve().parents[1] / "fmu_src" / "crossgear_core"


def core_module(name: str):
    package = load_core(CORE_SOURCE)
    return importlib.import_module(f"{package.__name__}.{name}")


def new_model(energy_bookkeeping=False, **parameters):
    """A GearTrain with baseline values overridden by FMU-named keyword pairs.

    Indexed names are passed with their brackets through a dict: new_model(**{"b[1]": 0.0}).
    """
    model = core_module("model").GearTrain(energy_bookkeeping=energy_bookkeeping)
    for name, value in parameters.items():
        model.set_parameter(name, value)
    return model
