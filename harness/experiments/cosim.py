"""A drivetrain co-simulation, run by one of three masters from one system description.

    result = run_cosim("models/drivetrain/system.toml", "libcosim", "runup", out_dir="out")

The system file is read once (harness.cosim.load_system), its FMUs built once, and the system
written as an SSP 1.0 package and as an OSP system structure into OUT_DIR/system/. Each master
then reads one of those files, not the TOML: fmpy (our fixed-step loop) and ecos the .ssp,
libcosim the OSP XML. So the three runs are of the same system as the files describe it.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Optional

from harness.build import DEFAULT_IMPLEMENTATION
from harness.cosim import master_ecos, master_fmpy, master_libcosim, master_threads
from harness.cosim.osp import write_osp
from harness.cosim.recording import MASTERS, CosimResult
from harness.cosim.checks import check_system
from harness.cosim.ssp import write_ssp
from harness.cosim.system import (System, build_system, load_system,
                                  read_model_descriptions)

DEFAULT_SYSTEM = Path(__file__).resolve().parents[2] / "models" / "drivetrain" / "system.toml"
SCENARIOS = ("runup", "hold", "coastdown")


@dataclass(frozen=True)
class Prepared:
    """A checked system and the files every master reads."""
    system: System
    fmus: dict          # component -> built FMU
    ssp: Path
    osp: Path           # folder holding OspSystemStructure.xml and the FMUs


def prepare(system_file: str | Path, scenario: Optional[str], out_dir: str | Path,
            overrides: Iterable[str] = (), step: Optional[float] = None,
            window: Optional[float] = None, fmus: Optional[dict] = None,
            implementation: str = DEFAULT_IMPLEMENTATION,
            backend: Optional[str] = None) -> Prepared:
    """`fmus`: those of an earlier prepare of the same system file and overrides (another
    scenario): a scenario sets values the master passes, never what an FMU is built from.
    `implementation`: the component FMUs' ("compiled" C or "python", harness.build);
    `backend`: CrossGearTrain's ("native" or "pythonfmu", harness.build.build_fmu)."""
    system = load_system(system_file, scenario, list(overrides), step=step, window=window)
    out = Path(out_dir) / "system"
    fmus = fmus or build_system(system, out / "fmus", implementation, backend)
    system = check_system(system, read_model_descriptions(fmus))
    ssp = write_ssp(system, fmus, out / f"{system.name}-{system.scenario}.ssp")
    osp = write_osp(system, fmus, out / f"osp-{system.scenario}").parent
    return Prepared(system, fmus, ssp, osp)


def run_prepared(prepared: Prepared, master: str,
                 on_window: Optional[Callable[[int, int], None]] = None,
                 threads: str = master_threads.DEFAULT) -> CosimResult:
    """`threads`: where libcosim and ecos call the FMUs, "calling" (this thread) or "pool"
    (their worker threads); our fmpy loop has only the calling thread."""
    if master not in MASTERS:
        raise ValueError(f"master {master!r}: choose one of {', '.join(MASTERS)}")
    master_threads.check_choice(threads, master)
    if master == "fmpy":
        return master_fmpy.run(prepared.ssp, on_window)
    if master == "libcosim":
        return master_libcosim.run(prepared.system, prepared.osp, prepared.fmus, on_window,
                                   threads)
    return master_ecos.run(prepared.system, prepared.ssp, on_window, threads)


def run_cosim(system_file: str | Path = DEFAULT_SYSTEM, master: str = "fmpy",
              scenario: Optional[str] = None, out_dir: str | Path = "out",
              overrides: Iterable[str] = (), step: Optional[float] = None,
              window: Optional[float] = None,
              on_window: Optional[Callable[[int, int], None]] = None,
              implementation: str = DEFAULT_IMPLEMENTATION,
              threads: str = master_threads.DEFAULT,
              backend: Optional[str] = None) -> CosimResult:
    prepared = prepare(system_file, scenario, out_dir, overrides, step, window,
                       implementation=implementation, backend=backend)
    return run_prepared(prepared, master, on_window, threads)
