"""The verification problem as the FMU declares it: parameters, inputs, tolerances.

The FMU is known only through its modelDescription: the reference solver receives the FMU's
declared parameter start values (so any build of CrossGearTrain is checked against the same
model), `model_values` (the study protocol, a study case) go to both solvers, and
`fmu_values` to the FMU alone (fault injection: a perturbed FMU parameter must fail).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Optional

from harness import fmi
from harness import reference as ref
from harness.protocol import PROTOCOL_SET
from harness.verification.tolerances import TOLERANCES, Tolerance


@dataclass
class Problem:
    folder: Path                      # extracted FMU
    md: Any
    params: dict                      # reference parameters: the FMU's declared start values
                                      # with `model_values` applied
    inputs: dict                      # reference inputs (torques)
    model_values: dict                # protocol and case values, applied to FMU and reference
    fmu_values: dict                  # start values applied to the FMU only
    rtol: float                       # the FMU's tolerances for this run (after overrides)
    atol: float
    tol: dict                         # case -> Tolerance
    say: Callable[[str], None] = lambda text: None     # progress inside a long case
    bars: bool = False                                 # progress bars in long sweeps
    fmu_file: Optional[Path] = None                    # the .fmu itself, to ship to a cluster
    scheduler: Optional[str] = None                    # a Dask scheduler for the long sweeps
    resume: Any = None                                 # verification/resume.py Resume, or None

    def start(self, extra: Optional[Mapping[str, Any]] = None) -> dict:
        return {**PROTOCOL_SET, **self.model_values, **self.fmu_values, **(extra or {})}


def declared_problem(md) -> tuple[dict, dict, float, float]:
    """(params, inputs, rtol, atol) from the start values in the model description."""
    starts = {v.name: v.start for v in md.modelVariables if v.start is not None}
    params = {}
    for name in ref.BASELINE:
        if name not in starts:
            raise fmi.FMUError(f"the FMU declares no parameter {name!r}")
        params[name] = float(starts[name])
    inputs = {name: float(starts[name]) for name in ref.BASELINE_INPUTS}
    return params, inputs, float(starts["rtol"]), float(starts["atol"])


def make_problem(folder: Path, md, model_values: Optional[Mapping[str, Any]] = None,
                 fmu_start_values: Optional[Mapping[str, Any]] = None,
                 tol: Optional[Mapping[str, Tolerance]] = None,
                 say: Callable[[str], None] = lambda text: None, bars: bool = False
                 ) -> Problem:
    """The Problem of an extracted FMU: its declared start values, `model_values` applied to
    both solvers, `fmu_start_values` to the FMU alone (each checked against its declaration)."""
    params, inputs, rtol, atol = declared_problem(md)
    variables = fmi.variables_by_name(md)
    both = _checked(variables, model_values)
    values = _checked(variables, fmu_start_values)
    if float(both.get("mesh_phase_source", 0)) != 0:
        raise ValueError("model_values: mesh_phase_source must be 0 (the reference "
                         "prescribes the mesh phase, docs/model.md §8)")
    params.update({k: float(v) for k, v in both.items() if k in ref.BASELINE})
    inputs.update({k: float(v) for k, v in both.items() if k in ref.BASELINE_INPUTS})
    rtol = float(values.get("rtol", both.get("rtol", rtol)))
    atol = float(values.get("atol", both.get("atol", atol)))
    return Problem(folder, md, params, inputs, both, values, rtol, atol,
                   dict(tol or TOLERANCES), say=say, bars=bars)


def _checked(variables, values: Optional[Mapping[str, Any]]) -> dict:
    """`values` by FMU name, each checked against its declared type and range."""
    return {name: fmi.check_value(fmi.lookup(variables, name), value)
            for name, value in (values or {}).items()}



# ---- the problem, rebuilt in a worker process ---------------------------------------------

def problem_spec(pb: Problem) -> dict:
    """What a worker needs to rebuild pb (a ModelDescription is re-read from the folder)."""
    return {"folder": str(pb.folder), "params": pb.params, "inputs": pb.inputs,
            "model_values": pb.model_values, "fmu_values": pb.fmu_values,
            "rtol": pb.rtol, "atol": pb.atol, "tol": pb.tol}


def problem(spec: Mapping[str, Any]) -> Problem:
    folder = Path(spec["folder"])
    return Problem(folder, fmi.model_description(folder, validate=False),
                     dict(spec["params"]), dict(spec["inputs"]), dict(spec["model_values"]),
                     dict(spec["fmu_values"]), spec["rtol"], spec["atol"], dict(spec["tol"]))
