"""Does a plain fmpy co-simulation loop end with exit status 0?

The loop of the report: CrossGearTrain (models/baseline.toml: rotation mode,
mesh_phase_source = 1) coupled to a PI governor and two instances of a fan load, getReal/setReal
around every 0.1 ms step, stats_reset toggled every 5 ms, 1000 steps, fmi2Terminate and no
fmi2FreeInstance; then the process simply exits (interpreter finalization, exit() handlers,
the libraries' destructors in _dl_fini).

Each run is a fresh Python process; the parent counts the exit statuses (0, a signal such as
SIGABRT from glibc's "corrupted double-linked list", or another code). The FMUs are built and
unpacked once; every run loads them from there, as a master would.

  --components real      PIGovernor and FanLoad of fmu_src/components (harness.build)
  --components standin   two tiny pythonfmu FMUs written here (default getters and setters),
                         as in the report, which was made before the components existed
  --variant fixed        CrossGearTrain as built (its slave empties pythonfmu's PyState at
                         Python exit: fmu_src/pythonfmu_fixes.py, shipped in every FMU)
  --variant unfixed      the same FMUs with CROSSGEAR_PYTHONFMU_EXIT_BUG=1: the fault kept

The cause (pythonfmu 0.7.0's wrapper, every copy of libpythonfmu-export.so): at exit() the
static destructor of its namespace-scope std::shared_ptr<PyState> frees the state and leaves
the pointer as it was; _dl_fini then runs the library's destructor onLibraryUnload ->
finalizePythonInterpreter() -> `pyState = nullptr`, which releases the freed control block a
second time (a write into a free heap chunk). glibc notices at the next free that consolidates
(openblas' thread shutdown, libgfortran's close_units), after all output is written.

Run:  python benchmarks/exit_abort.py [-n 50] [--components real] [--variant fixed]
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

STEP = 1e-4                 # s
RESET_EVERY = 50            # steps: stats_reset toggled every 5 ms
ENV_KEEP_FAULT = "CROSSGEAR_PYTHONFMU_EXIT_BUG"

_STANDIN = '''
from pythonfmu import Fmi2Causality as C, Fmi2Initial as I, Fmi2Slave, Fmi2Variability as V, Real

_ALIVE = []   # kept alive, as the project's slaves do


class {cls}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _ALIVE.append(self)
        self.{inp} = {start}
        self.tau = 0.0
        self.integral = 0.0
        self.register_variable(Real("{inp}", causality=C.input, variability=V.continuous))
        self.register_variable(Real("tau", causality=C.output, variability=V.continuous,
                                    initial=I.exact))

    def do_step(self, current_time, step_size):
        {step}
        return True
'''
STANDINS = {
    "governor": dict(cls="StandinGovernor", inp="w_meas", start=60.0,
                     step="e = 62.8 - self.w_meas; self.integral += e * step_size; "
                          "self.tau = max(-400.0, min(400.0, 20.0 * e + 100.0 * self.integral))"),
    "fan": dict(cls="StandinFan", inp="w", start=30.0,
                step="self.tau = 2e-3 * self.w * abs(self.w)"),
}


# ---------------------------------------------------------------- one loop (child process)
def _slave(folder: Path, name: str):
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(folder))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def child(folder: Path, steps: int) -> int:
    gear, g = _slave(folder / "gear", "gear")
    gov, p = _slave(folder / "governor", "governor")
    fan1, f = _slave(folder / "fan", "fan1")
    fan2, _ = _slave(folder / "fan", "fan2")
    slaves = (gear, gov, fan1, fan2)
    for s in slaves:
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
    for s in slaves:
        s.exitInitializationMode()
    t, reset = 0.0, False
    for k in range(steps):
        w_in, w1, w2 = gear.getReal([g["w_in"], g["w_out1"], g["w_out2"]])
        gov.setReal([p["w_meas"]], [w_in])
        fan1.setReal([f["w"]], [w1])
        fan2.setReal([f["w"]], [w2])
        tau = gov.getReal([p["tau"]])[0]
        t1 = fan1.getReal([f["tau"]])[0]
        t2 = fan2.getReal([f["tau"]])[0]
        gear.setReal([g["tau_in"], g["tau_load1"], g["tau_load2"]], [tau, t1, t2])
        if k % RESET_EVERY == 0:
            reset = not reset
            gear.setBoolean([g["stats_reset"]], [reset])
        for s in slaves:
            s.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        t = (k + 1) * STEP
    w_in = gear.getReal([g["w_in"]])[0]
    for s in slaves:
        s.terminate()          # and no fmi2FreeInstance: the process simply exits
    print(f"loop done: t = {t:.4f} s, w_in = {w_in:.6g} rad/s", flush=True)
    return 0


# ---------------------------------------------------------------- the parent
def _unpack(fmu: Path, folder: Path) -> None:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)


def build(out: Path, components: str, gear_fmu: Path | None = None) -> Path:
    """out/gear, out/governor, out/fan: the FMUs unpacked (and the .fmu files beside them);
    gear_fmu: a CrossGearTrain.fmu already built (default: built from models/baseline.toml)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from harness.build import build_component, build_fmu
    out.mkdir(parents=True, exist_ok=True)
    _unpack(gear_fmu or build_fmu(ROOT / "models" / "baseline.toml", out), out / "gear")
    for role in ("governor", "fan"):
        if components == "real":
            # the pythonfmu builds: the exit fault under study is pythonfmu's
            _unpack(build_component(role, out, implementation="python"), out / role)
            continue
        src = out / "standin_src"
        src.mkdir(exist_ok=True)
        script = src / f"exitabort_{role}.py"       # a module name of its own
        script.write_text(textwrap.dedent(_STANDIN.format(**STANDINS[role])))
        subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", script.name, "-d",
                        str(out)], cwd=src, check=True, capture_output=True)
        _unpack(out / f"{STANDINS[role]['cls']}.fmu", out / role)
    (out / "components.txt").write_text(components)
    return out


def describe(code: int) -> str:
    if code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit {code}"


def run(folder: Path, n: int, steps: int, variant: str, verbose: bool = False) -> dict:
    """n fresh processes of the loop: {"exit 0": k, "SIGABRT": m, ...} and how many finished
    the loop (printed its last line) before the process ended."""
    env = dict(os.environ)
    env.pop(ENV_KEEP_FAULT, None)
    if variant == "unfixed":
        env[ENV_KEEP_FAULT] = "1"
    counts: collections.Counter = collections.Counter()
    finished = 0
    for i in range(n):
        proc = subprocess.run([sys.executable, __file__, "--child", str(folder),
                               "--steps", str(steps)],
                              capture_output=True, text=True, env=env, timeout=900)
        status = describe(proc.returncode)
        counts[status] += 1
        done = "loop done" in proc.stdout
        finished += done
        if verbose or (proc.returncode != 0 and not done):
            tail = [line for line in proc.stderr.strip().splitlines()
                    if "warning" not in line][-2:]
            print(f"  run {i + 1}: {status}; loop finished: {done}; stderr: {tail}",
                  flush=True)
    return {"statuses": dict(counts), "loop_finished": finished}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=50, help="runs (fresh processes), default 50")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--components", choices=("real", "standin"), default="real")
    parser.add_argument("--variant", choices=("fixed", "unfixed"), default="fixed")
    parser.add_argument("--fmus", type=Path, help="a folder to build into once and reuse")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("-v", "--verbose", action="store_true")
    args = parser.parse_args(argv)
    if args.child:
        return child(args.child, args.steps)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.fmus or Path(tmp) / "fmus"
        marker = folder / "components.txt"
        if not (marker.exists() and marker.read_text() == args.components):
            build(folder, args.components)
        start = time.perf_counter()
        result = run(folder, args.n, args.steps, args.variant, verbose=args.verbose)
        took = time.perf_counter() - start
    ok = result["statuses"].get("exit 0", 0)
    print(json.dumps({"components": args.components, "variant": args.variant, "runs": args.n,
                      "steps": args.steps, "exit_0": ok, "not_0": args.n - ok, **result,
                      "seconds": round(took, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
