"""The FMI Cross-Check kit as data: models/crosscheck.toml read, each model's FMU built with its
own start values, its input file and its reference written in the Cross-Check layout.

    kit = load_kit()                                  # models/crosscheck.toml
    folders = write_kit(kit, "xc", backend="native")  # DIR/fmus/2.0/cs/linux64/CrossGearTrain/...

A model folder holds <Model>.fmu, <Model>_ref.csv (the reference solver's outputs at every
communication point), <Model>_in.csv (a driven model's inputs at every communication point),
<Model>_ref.opt and README.md. The reference is harness/reference's 6-DOF run
(simulate_schedule), which shares no code with the FMU: it reads the FMU's declared start
values, and takes each input as the FMU gets it from a master, the value at t_k held over
[t_k, t_k+1).
"""
from __future__ import annotations

import math
import re
import shutil
import tempfile
import tomllib
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from fmpy.util import write_csv

from fmu_src import model_file
from harness import fmi, reference as ref
from harness.build import build_fmu
from harness.verification.problem import declared_problem

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_KIT = ROOT / "models" / "crosscheck.toml"
TOOL = "CrossGearTrain"               # the Cross-Check's Tool_ID of the exporting tool
LAYOUT = ("fmus", "2.0", "cs", "linux64", TOOL)
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
# the outputs the reference solver gives, by FMU name
REFERENCE_OUTPUTS: dict[str, Callable] = {
    "w_in": lambda run: run.w_in, "w_out1": lambda run: run.w_out1,
    "w_out2": lambda run: run.w_out2,
    **{f"F_mesh[{i}]": (lambda run, i=i: run.F_mesh[:, i - 1]) for i in range(1, 5)},
}
TORQUES = ("tau_in", "tau_load1", "tau_load2")


class KitError(ValueError):
    """A kit file that cannot be used; the message names the file, the key and why."""


@dataclass(frozen=True)
class InputSchedule:
    """One input's piecewise-linear schedule, sampled at the communication points."""
    name: str
    t: tuple[float, ...]
    value: tuple[float, ...]

    def at(self, times: np.ndarray) -> np.ndarray:
        return np.interp(times, self.t, self.value)


@dataclass(frozen=True)
class KitModel:
    name: str
    description: str
    model: Path                       # the model file the values start from
    values: dict                      # every parameter and input: the model file's, `set` over
    stop: float                       # s
    inputs: tuple[InputSchedule, ...]


@dataclass(frozen=True)
class Kit:
    step: float                       # s, the communication step
    outputs: tuple[str, ...]
    models: tuple[KitModel, ...]
    source: Path

    def times(self, model: KitModel) -> np.ndarray:
        """The communication points 0, h, ..., stop (k*h, not accumulated)."""
        return np.arange(round(model.stop / self.step) + 1) * self.step


# ---- reading ------------------------------------------------------------------------------

def load_kit(path: str | Path = DEFAULT_KIT) -> Kit:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise KitError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise KitError(f"{path}: not valid TOML: {exc}") from None
    _known(data, ("step", "outputs", "models"), str(path))
    step = _positive(data.get("step"), f"{path}: step")
    outputs = data.get("outputs")
    if not isinstance(outputs, list) or not outputs:
        raise KitError(f"{path}: outputs: expected a list of output names")
    for name in outputs:
        if name not in REFERENCE_OUTPUTS:
            raise KitError(f"{path}: outputs: {name!r} is not an output the reference solver "
                           f"gives ({', '.join(REFERENCE_OUTPUTS)})")
    models = data.get("models")
    if not isinstance(models, dict) or not models:
        raise KitError(f"{path}: no [models.NAME] table")
    return Kit(step, tuple(outputs),
               tuple(_model(name, table, path, step) for name, table in models.items()), path)


def _model(name: str, table, path: Path, step: float) -> KitModel:
    where = f"{path}: models.{name}"
    if not NAME.match(name):
        raise KitError(f"{where}: a model name is a letter followed by letters, digits or _ "
                       "(it names a folder and the .fmu)")
    if not isinstance(table, dict):
        raise KitError(f"{where}: expected a table")
    _known(table, ("description", "model", "set", "stop", "input"), where)
    model = (path.parent / str(table.get("model", ""))).resolve()
    if not model.is_file():
        raise KitError(f"{where}: model = {table.get('model')!r}: no file {model}")
    try:
        base = model_file.load_model(model)
        values = {**base, **model_file.expand(table.get("set", {}), base=base, source=where)}
    except model_file.ModelFileError as exc:
        raise KitError(str(exc)) from None
    stop = _positive(table.get("stop"), f"{where}: stop")
    if not math.isclose(stop / step, round(stop / step), rel_tol=0, abs_tol=1e-9):
        raise KitError(f"{where}: stop = {stop!r} s is not a whole number of steps of "
                       f"{step!r} s")
    inputs = tuple(_input(key, spec, values, stop, f"{where}.input.{key}")
                   for key, spec in table.get("input", {}).items())
    return KitModel(name, str(table.get("description", "")), model, values, stop, inputs)


def _input(name: str, spec, values: dict, stop: float, where: str) -> InputSchedule:
    if name not in TORQUES + ("f_mesh",):
        raise KitError(f"{where}: {name!r} is not a Real input of the FMU "
                       f"({', '.join(TORQUES + ('f_mesh',))})")
    if not isinstance(spec, dict) or set(spec) != {"t", "value"}:
        raise KitError(f"{where}: expected {{t = [...], value = [...]}}")
    t, value = spec["t"], spec["value"]
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                  for x in [*t, *value])
    if not numbers or len(t) != len(value) or len(t) < 2:
        raise KitError(f"{where}: t and value must be equally long lists of at least two "
                       "finite numbers")
    if t[0] != 0 or any(b <= a for a, b in zip(t, t[1:])) or t[-1] < stop:
        raise KitError(f"{where}: t must increase strictly from 0 to at least stop = "
                       f"{stop!r} s")
    if value[0] != values[name]:
        raise KitError(f"{where}: the first value {value[0]!r} is not the input's start value "
                       f"{values[name]!r} (masters differ in whether they set an input before "
                       "initialization; set the start value in `set`)")
    return InputSchedule(name, tuple(map(float, t)), tuple(map(float, value)))


def _known(table: dict, keys, where: str) -> None:
    unknown = [k for k in table if k not in keys]
    if unknown:
        raise KitError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(keys)})")


def _positive(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= 0:
        raise KitError(f"{where}: expected a positive number of seconds, got {value!r}")
    return float(value)


# ---- writing ------------------------------------------------------------------------------

def version() -> str:
    """The Cross-Check's Tool_Version: this project's version."""
    try:
        return metadata.version("crossgeartrain")
    except metadata.PackageNotFoundError:
        return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


def model_folder(out_dir: str | Path, name: str) -> Path:
    return Path(out_dir).joinpath(*LAYOUT, version(), name)


def write_kit(kit: Kit, out_dir: str | Path, backend: Optional[str] = None,
              say: Callable[[str], None] = lambda text: None) -> list[Path]:
    """Every model's folder written under OUT_DIR (the vendor repository's root); their
    paths."""
    folders = []
    for model in kit.models:
        folder = model_folder(out_dir, model.name)
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        say(f"{model.name}: building the FMU")
        fmu = build_model_fmu(model, folder, backend)
        times = kit.times(model)
        inputs = {i.name: i.at(times) for i in model.inputs}
        if inputs:
            write_csv(folder / f"{model.name}_in.csv", table(times, inputs))
        say(f"{model.name}: the reference solver over {model.stop:g} s")
        write_csv(folder / f"{model.name}_ref.csv",
                  table(times, reference(fmu, times, inputs, kit.outputs)))
        (folder / f"{model.name}_ref.opt").write_text(ref_opt(kit, model))
        (folder / "README.md").write_text(readme(kit, model, fmu), encoding="utf-8")
        folders.append(folder)
    return folders


def build_model_fmu(model: KitModel, folder: Path, backend: Optional[str]) -> Path:
    """folder/<Model>.fmu with the model's values as its start values."""
    with tempfile.TemporaryDirectory(prefix="crossgear-xc-") as tmp:
        source = Path(tmp) / f"{model.name}.toml"
        source.write_text(model_file.dump_model(model.values, f"Cross-Check model "
                                                f"{model.name} over {model.model}"))
        built = build_fmu(source, Path(tmp) / "fmu", backend=backend)
        target = folder / f"{model.name}.fmu"
        shutil.move(built, target)
    return target


def table(times: np.ndarray, columns: dict) -> np.ndarray:
    """A structured array: time, then the columns in order (fmpy's result form)."""
    rows = np.empty(len(times), dtype=[("time", float)] + [(n, float) for n in columns])
    rows["time"] = times
    for name, values in columns.items():
        rows[name] = values
    return rows


def reference(fmu: Path, times: np.ndarray, inputs: dict, outputs) -> dict:
    """{output: values at `times`} of the reference solver, from the FMU's declared start
    values and the inputs held over each communication step."""
    md = fmi.model_description(fmu)
    params, torques, rtol, atol = declared_problem(md)
    starts = {v.name: v.start for v in md.modelVariables if v.start is not None}
    options = {"mesh_phase_source": int(starts["mesh_phase_source"]),
               "start_state": int(starts["start_state"]),
               "w_in_start": float(starts["w_in_start"])}
    n = len(times) - 1

    def held(name, start):
        return inputs[name][:n] if name in inputs else np.full(n, float(start))
    prescribed = options["mesh_phase_source"] == 0
    sched = ref.schedule(times, *(held(name, torques[name]) for name in TORQUES),
                         f_mesh=held("f_mesh", starts["f_mesh"]) if prescribed else None)
    run = ref.simulate_schedule({**params, **options}, sched)
    return {name: REFERENCE_OUTPUTS[name](run) for name in outputs}


def ref_opt(kit: Kit, model: KitModel) -> str:
    rtol = float(model.values["rtol"])
    return (f"StartTime,0.0\nStopTime,{model.stop!r}\nStepSize,{kit.step!r}\n"
            f"RelTol,{rtol!r}\n")


def readme(kit: Kit, model: KitModel, fmu: Path) -> str:
    md = fmi.model_description(fmu)
    driven = ", ".join(i.name for i in model.inputs) or "none (the start values)"
    return f"""# {model.name}

{model.description}.

- FMU: {model.name}.fmu, {md.generationTool}; FMI 2.0 co-simulation, modelIdentifier
  {md.coSimulation.modelIdentifier}. It runs with its start values as they are (the model's
  values are built in); no tool, licence or Python is needed beyond what the FMU holds.
- Communication step {kit.step:g} s from 0 to {model.stop:g} s ({model.name}_ref.opt).
- Inputs from {model.name}_in.csv: {driven}; each value is the input at that communication
  point, held over the step.
- {model.name}_ref.csv: {", ".join(kit.outputs)} at every communication point, computed by
  CrossGearTrain's independent reference solver (harness/reference: the 6-DOF equations of
  docs/model.md written apart from the FMU's code, DOP853 at rtol 1e-10 restarted at every
  contact boundary) from the FMU's declared start values.
- Made by `crossgear crosscheck` from {kit.source.name} (model file {model.model.name}).
"""
