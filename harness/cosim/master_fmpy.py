"""The fmpy master: a fixed-step loop of our own over fmpy's FMU2Slave, reading the SSP package.

The loop is the one libcosim and ecos run (fixed step, Jacobi): every component steps from t_k
to t_k+1 = (k+1)*h on the inputs it holds, then every connection copies its source's output to
its target's input. So each connection delays by one step, the same under the three masters.
Initialization passes the connections too, before exitInitializationMode (the gear's start
state is the equilibrium of the torques it holds then: docs/model.md §4): connection by
connection in the file's order (Gauss-Seidel), repeated until no input changes; the drivetrain
settles in two or three passes.

Values move by value reference in one getReal/setReal per component and type per step, not by
name, each through the FMU's C function itself (fmpy's FMU2Slave.dll attribute: fmpy's Python
wrapper around every call, its logging hook and status check, costs 1-1.5 us a call, as much as
a call into a compiled component; the status is checked here instead). A set call whose values
are all what the target already holds is skipped (the clock's reset changes once a window, and
a pythonfmu call costs some 5 us): the target's inputs are the same either way.
"""
from __future__ import annotations

import functools
import tempfile
import time
import zipfile
from contextlib import ExitStack
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from fmpy.fmi2 import fmi2Boolean, fmi2True, fmi2Integer, fmi2Real, fmi2ValueReference
from lxml import etree

from harness import fmi
from harness.cosim.recording import CosimResult, WindowProgress, Timing, columns, reads, window_steps
from harness.cosim.ssp import NS, SSD_FILE, read_ssp
from harness.cosim.system import System

INIT_PASSES = 8        # a loop of direct feedthroughs that has not settled by then is an error


def ssp_fmus(ssp: str | Path, folder: str | Path) -> dict[str, Path]:
    """{component: extracted FMU folder} of an SSP package, each distinct FMU extracted once."""
    folder = Path(folder)
    with zipfile.ZipFile(ssp) as z:
        root = etree.fromstring(z.read(SSD_FILE))
        sources = {el.get("name"): el.get("source")
                   for el in root.findall("ssd:System/ssd:Elements/ssd:Component", NS)}
        extracted: dict[str, Path] = {}
        for source in sorted(set(sources.values())):
            fmu = folder / Path(source).name
            fmu.write_bytes(z.read(source))
            extracted[source] = folder / (Path(source).stem + "_unzipped")
            with zipfile.ZipFile(fmu) as f:
                f.extractall(extracted[source])
    return {name: extracted[source] for name, source in sources.items()}


class _Side:
    """The value references one component reads (outputs) or writes (inputs), by type."""

    def __init__(self, inst: fmi.Instance):
        self.inst = inst
        self.vrs: dict[str, list[int]] = {"Real": [], "Integer": [], "Boolean": []}

    def add(self, name: str) -> tuple[str, int]:
        var = fmi.lookup(self.inst.variables, name)
        self.vrs[var.type].append(var.valueReference)
        return var.type, len(self.vrs[var.type]) - 1


_FAILED = 1           # a status above fmi2Warning: fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending


class _Call:
    """One fmi2Get/fmi2Set call with its arrays allocated once (fmpy's getReal allocates
    two ctypes arrays per call, which was most of the loop's cost), through the C function."""

    def __init__(self, slave, kind: str, type_: str, vrs: list[int], component: str):
        self.name = f"{component}: fmi2{kind}{type_}"
        self.vrs = (fmi2ValueReference * len(vrs))(*vrs)
        self.values = (_C_TYPE[type_] * len(vrs))()
        # the C call with its arguments bound: calling it runs no Python frame
        self.call = functools.partial(getattr(slave.dll, f"fmi2{kind}{type_}"),
                                      slave.component, self.vrs, len(vrs), self.values)
        self.dirty = True     # a set: its values differ from what the target holds

    def __call__(self) -> None:
        status = self.call()
        if status > _FAILED:
            self.failed(status)

    def failed(self, status: int) -> None:
        raise fmi.FMUError(f"{self.name} of value references {list(self.vrs)} returned "
                           f"status {status}")


class _Links:
    """Every connection as positions in per-component get and set calls."""

    def __init__(self, system: System, insts: dict[str, fmi.Instance]):
        self.gets = {name: _Side(inst) for name, inst in insts.items()}
        self.sets = {name: _Side(inst) for name, inst in insts.items()}
        self.moves = []      # (source, type, position) -> (target, type, position)
        for c in system.connections:
            src = (c.source_component, *self.gets[c.source_component].add(c.source_variable))
            dst = (c.target_component, *self.sets[c.target_component].add(c.target_variable))
            self.moves.append((src, dst))
        self.get_calls = {(n, t): _Call(side.inst.slave, "Get", t, vrs, n)
                          for n, side in self.gets.items() for t, vrs in side.vrs.items() if vrs}
        self.set_calls = {(n, t): _Call(side.inst.slave, "Set", t, vrs, n)
                          for n, side in self.sets.items() for t, vrs in side.vrs.items() if vrs}
        self.copies = [(self.get_calls[src[0], src[1]].values, src[2],
                        self.set_calls[dst[0], dst[1]], dst[2])
                       for src, dst in self.moves]
        self.get_list = list(self.get_calls.values())
        self.set_list = list(self.set_calls.values())

    def settle_pass(self) -> bool:
        """One Gauss-Seidel pass for initialization: each connection in the file's order, its
        source read after the connections before it were set (so a chain of direct
        feedthroughs sees consistent inputs); True if an input changed."""
        changed = False
        for (src, s_type, s_pos), (dst, d_type, d_pos) in self.moves:
            source, target = self.gets[src], self.sets[dst]
            value = _getter(source.inst.slave, s_type)([source.vrs[s_type][s_pos]])[0]
            vr = target.vrs[d_type][d_pos]
            if _getter(target.inst.slave, d_type)([vr])[0] != value:
                changed = True
                _setter(target.inst.slave, d_type)([vr], [value])
        return changed

    def transfer(self) -> None:
        """Copy every connection once, Jacobi: all reads before any write; a set whose
        values are all unchanged is not made (every set is made the first time)."""
        for call in self.get_list:      # call.call(), not call(): no Python frame a call
            status = call.call()
            if status > _FAILED:
                call.failed(status)
        for src, i, dst, j in self.copies:
            value = src[i]
            if dst.values[j] != value:
                dst.values[j] = value
                dst.dirty = True
        for call in self.set_list:
            if call.dirty:
                status = call.call()
                if status > _FAILED:
                    call.failed(status)
                call.dirty = False


class _Recorder:
    """The recorded Real values, one getReal per component that has some."""

    def __init__(self, reads: list[tuple[str, str]], insts: dict[str, fmi.Instance]):
        sides = {}
        self.where = []          # per column: (call index, position)
        for component, name in reads:
            side = sides.setdefault(component, _Side(insts[component]))
            self.where.append((component, side.add(name)[1]))
        self.calls = {c: _Call(side.inst.slave, "Get", "Real", side.vrs["Real"], c)
                      for c, side in sides.items()}

    def read(self) -> list[float]:
        for call in self.calls.values():
            call()
        return [self.calls[c].values[i] for c, i in self.where]


_C_TYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}


def _getter(slave, type_: str):
    return {"Real": slave.getReal, "Integer": slave.getInteger,
            "Boolean": slave.getBoolean}[type_]


def _setter(slave, type_: str):
    return {"Real": slave.setReal, "Integer": slave.setInteger,
            "Boolean": slave.setBoolean}[type_]


def run(ssp: str | Path, on_window: Optional[Callable[[int, int], None]] = None,
        echo: Optional[Callable[[int, str], None]] = fmi.print_warnings) -> CosimResult:
    """Run the system of an SSP package written by harness.cosim.write_ssp."""
    system = read_ssp(ssp)
    n_window = window_steps(system)
    n_windows = system.steps // n_window
    with tempfile.TemporaryDirectory(prefix="crossgear-cosim-") as tmp, ExitStack() as stack:
        folders = ssp_fmus(ssp, tmp)
        insts = {}
        for c in system.components:
            start = {**c.values(), **{f.variable: f.value for f in system.fixed_inputs
                                      if f.component == c.name}}
            insts[c.name] = stack.enter_context(fmi.instance(
                folders[c.name], start, instance_name=c.name, echo=echo, initialize=False))
        links = _Links(system, insts)
        for _ in range(INIT_PASSES):
            if not links.settle_pass():
                break
        else:
            raise fmi.FMUError(f"{system.name}: the connections did not settle in "
                               f"{INIT_PASSES} passes during initialization")
        for inst in insts.values():
            fmi.exit_initialization(inst)
        recorder = _Recorder(reads(system), insts)
        rows = np.empty((n_windows, len(columns())))
        timing = Timing(do_step={name: 0.0 for name in insts})
        progress = WindowProgress(n_windows, on_window)
        h, k = system.step, 0
        slaves = [(name, inst.slave.dll.fmi2DoStep, inst.slave.component)
                  for name, inst in insts.items()]
        for w in range(n_windows):
            for _ in range(n_window):
                t = k * h
                for name, do_step, component in slaves:
                    t0 = time.perf_counter()
                    status = do_step(component, t, h, fmi2True)
                    timing.do_step[name] += time.perf_counter() - t0
                    if status > _FAILED:
                        said = "; ".join(text for _, text in insts[name].messages[-2:])
                        raise fmi.FMUError(
                            f"{name}: doStep at t = {t!r} s, h = {h!r} s failed (status "
                            f"{status}); " + (f"the FMU said: {said}" if said else
                                              "the FMU's reason is on stderr above"))
                links.transfer()
                k += 1
            rows[w, 0] = k * h
            rows[w, 1:] = recorder.read()
            progress.window()
        timing.total = progress.elapsed()
    return CosimResult("fmpy", system.name, system.scenario, system.step, system.window,
                       n_windows * n_window * system.step, rows, timing)
