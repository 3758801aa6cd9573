"""A Cross-Check model run under each importing master: fmpy, libcosim and ecos, as their users
run one FMU with an input file, and the result written and judged as the Cross-Check does.

    files = model_files(folder)                       # its _ref.opt, _ref.csv, _in.csv, once
    result = run_model("libcosim", folder, files)     # fmpy's result form
    problem = write_result(out_dir, "libcosim", folder, files, result)

Every master gets the inputs the same way: the value of <Model>_in.csv at the communication
point t_k set before the step from t_k (the first one as the start value), and reports the
outputs at every communication point, t = 0 included. A result is judged by fmpy.cross_check's
validate_result against <Model>_ref.csv over the _ref.opt's interval, and filed under
results/2.0/cs/linux64/<master>/<master version>/CrossGearTrain/<version>/<Model>/ with
<Model>_out.csv and an empty `passed` (or `failed` holding the problem), where
fmpy.cross_check.validate_vendor_repo checks it again.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Optional

import numpy as np
from fmpy.cross_check import validate_result
from fmpy.util import read_csv, read_ref_opt_file, write_csv

from harness import fmi
from harness.cosim import master_threads
from harness.crosscheck.kit import LAYOUT, table

MASTERS = ("fmpy", "libcosim", "ecos")
TOOL_IDS = {"fmpy": "FMPy", "libcosim": "libcosim", "ecos": "ecos"}
DISTRIBUTIONS = {"fmpy": "fmpy", "libcosim": "libcosimpy", "ecos": "ecospy"}
INSTANCE = "gear"


def run_master(master: str, fmu: str | Path, step: float, stop: float,
               inputs: Optional[np.ndarray], outputs) -> np.ndarray:
    """The outputs at t = 0, h, ..., stop under `master`; `inputs`: a structured array (time,
    then inputs) sampled at those points, or None."""
    if master not in MASTERS:
        raise ValueError(f"master {master!r}: choose one of {', '.join(MASTERS)}")
    n = int(round(stop / step))
    driven = {} if inputs is None else {name: inputs[name] for name in inputs.dtype.names[1:]}
    for name, values in driven.items():
        if len(values) < n + 1:
            raise ValueError(f"input {name}: {len(values)} samples for {n + 1} communication "
                             "points")
    run = {"fmpy": _fmpy, "libcosim": _libcosim, "ecos": _ecos}[master]
    return run(Path(fmu), step, n, driven, list(outputs))


def _fmpy(fmu: Path, step: float, n: int, driven: dict, outputs: list) -> np.ndarray:
    import fmpy
    given = None if not driven else table(np.arange(n + 1) * step, driven)
    return fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=n * step, step_size=step,
                             output_interval=step, input=given, output=outputs)


def _references(fmu: Path, names) -> list[int]:
    variables = fmi.variables_by_name(fmi.model_description(fmu, validate=False))
    return [variables[name].valueReference for name in names]


def _libcosim(fmu: Path, step: float, n: int, driven: dict, outputs: list) -> np.ndarray:
    execution_module, enums, cosim_log, observers = master_threads.import_libcosimpy()
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimSlave import CosimLocalSlave
    cosim_log.log_output_level(cosim_log.CosimLogLevel.WARNING)
    inputs, reads = _references(fmu, driven), _references(fmu, outputs)
    with master_threads.calling_thread_libcosim(master_threads.CALLING):
        execution = execution_module.CosimExecution.from_step_size(
            step_size=int(round(step * 1e9)))
    slave = execution.add_local_slave(
        local_slave=CosimLocalSlave(fmu_path=str(fmu), instance_name=INSTANCE))
    observer = observers.CosimObserver.create_time_series(buffer_size=n + 2)
    execution.add_observer(observer=observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    for vr in reads:
        observer.start_time_series(slave_index=slave, value_reference=vr,
                                   variable_type=enums.CosimVariableType.REAL)
    for vr, values in zip(inputs, driven.values()):
        execution.real_initial_value(slave_index=slave, variable_reference=vr,
                                     value=float(values[0]))
    for k in range(n):
        if inputs:          # applied when the next step begins: the step from t_k
            override.slave_real_values(slave, inputs, [float(v[k]) for v in driven.values()])
        if not execution.step(step_count=1):
            raise fmi.FMUError(f"libcosim: the step from t = {k * step!r} s failed")
    columns = {name: _samples(observer, slave, vr, n, name) for name, vr in zip(outputs, reads)}
    return table(np.arange(n + 1) * step, columns)


def _samples(observer, slave: int, vr: int, n: int, name: str) -> np.ndarray:
    """Steps 0..n of one time series. libcosimpy 0.0.6 leaves the newest sample out of a
    read from step 0 (from_step=0, count=6 gives steps 0..4 after 5 steps), so step 0 is
    read apart from steps 1..n."""
    _, first_steps, first = observer.time_series_real_samples(
        slave_index=slave, value_reference=vr, from_step=0, sample_count=2)
    _, steps, values = observer.time_series_real_samples(
        slave_index=slave, value_reference=vr, from_step=1, sample_count=n)
    got = [*list(first_steps)[:1], *steps]
    if got != list(range(n + 1)):
        raise fmi.FMUError(f"libcosim: {name} sampled at steps {got[:3]}...{got[-2:]}, not "
                           f"0..{n}")
    return np.array([first[0], *values])


def _ecos(fmu: Path, step: float, n: int, driven: dict, outputs: list) -> np.ndarray:
    from ecospy import EcosSimulation, EcosSimulationStructure
    rows = np.empty((n + 1, len(outputs)))
    names = [f"{INSTANCE}::{name}" for name in outputs]
    with master_threads.calling_thread_tbb(master_threads.CALLING):
        structure = EcosSimulationStructure()
        structure.add_model(INSTANCE, str(fmu))
        with EcosSimulation(structure=structure, step_size=step) as sim:
            for name, values in driven.items():
                sim.set_real(f"{INSTANCE}::{name}", float(values[0]))
            sim.init()
            rows[0] = [sim.get_real(name) for name in names]
            for k in range(n):
                for name, values in driven.items():
                    sim.set_real(f"{INSTANCE}::{name}", float(values[k]))
                sim.step(1)
                rows[k + 1] = [sim.get_real(name) for name in names]
            sim.terminate()
    return table(np.arange(n + 1) * step, dict(zip(outputs, rows.T)))


# ---- the Cross-Check's judgement and its files ---------------------------------------------

def master_version(master: str) -> str:
    return metadata.version(DISTRIBUTIONS[master])


@dataclass(frozen=True)
class ModelFiles:
    """What a model folder of the kit gives a master and the judgement, read once."""
    opt: dict                       # <Model>_ref.opt
    reference: np.ndarray           # <Model>_ref.csv
    inputs: Optional[np.ndarray]    # <Model>_in.csv, or None


def model_files(folder: Path) -> ModelFiles:
    name = folder.name
    given = folder / f"{name}_in.csv"
    return ModelFiles(read_ref_opt_file(str(folder / f"{name}_ref.opt")),
                      read_csv(str(folder / f"{name}_ref.csv")),
                      read_csv(str(given)) if given.is_file() else None)


def run_model(master: str, folder: Path, files: ModelFiles) -> np.ndarray:
    """One model folder of the kit (its .fmu and `files`, model_files(folder)) run under
    `master`, recording the reference's columns."""
    opt = files.opt
    return run_master(master, folder / f"{folder.name}.fmu", opt["StepSize"],
                      opt["StopTime"] - opt["StartTime"], files.inputs,
                      files.reference.dtype.names[1:])


def judge(files: ModelFiles, result: np.ndarray) -> Optional[str]:
    """fmpy.cross_check's verdict on a result of a model: None, or the problem."""
    return validate_result(result=result, reference=files.reference,
                           t_start=files.opt["StartTime"], t_stop=files.opt["StopTime"])


def result_folder(out_dir: str | Path, master: str, folder: Path) -> Path:
    """results/2.0/cs/linux64/<master>/<its version>/CrossGearTrain/<version>/<Model>/"""
    version, model = folder.parent.name, folder.name
    fmi_version, fmi_type, platform, tool = LAYOUT[1:]
    return Path(out_dir).joinpath("results", fmi_version, fmi_type, platform, TOOL_IDS[master],
                                  master_version(master), tool, version, model)


def write_result(out_dir: str | Path, master: str, folder: Path, files: ModelFiles,
                 result: np.ndarray) -> Optional[str]:
    """<Model>_out.csv and `passed` (or `failed`, holding the problem) in the master's result
    folder; the problem, or None."""
    target = result_folder(out_dir, master, folder)
    target.mkdir(parents=True, exist_ok=True)
    for old in ("passed", "failed"):
        (target / old).unlink(missing_ok=True)
    write_csv(str(target / f"{folder.name}_out.csv"), result)
    problem = judge(files, result)
    if problem is None:
        (target / "passed").write_text("")
    else:
        (target / "failed").write_text(problem + "\n")
    return problem
