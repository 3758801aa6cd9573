"""Files of the orbits stage: each study case's orbits.json and members.json under DIR/orbits/,
and DIR/orbits/summary.json, the landmarks of every case across the studies.

    jumps = write_case(result, job, "out/orbits", rows)  # <key>/orbits.json, members.json
    summary = studies_summary("out/orbits", [(job, result, jumps), ...])  # summary.json

orbits.json is output/orbits_files.py's document with the sweep jumps of the job's first
member (the figures drawn with that member's sweep points); members.json lists every study
case that runs the job's model, each with its own sweep's jumps matched to the branches.
summary.json: {"studies": {study: {"label", "cases": [{"value", "case", "key", "max_period",
"landmarks", "hysteresis", "jumps"}]}}} (analysis/orbit_landmarks.py on each case's typed
OrbitsResult; a jump with its "text"), from the cases written in this run, not from the
folders found under DIR/orbits (a folder left by an earlier run is not this run's).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

from harness.analysis import orbit_landmarks as marks
from harness.output.orbits_files import orbits_document, sweep_jumps, write_document
from harness.output.sweep_csv import read_csv

SUMMARY = "summary.json"
MEMBERS = "members.json"


def write_case(result, job, out_dir: str | Path, rows: Sequence[Sequence[Mapping]],
               figure: bool = True) -> list[list[dict]]:
    """OUT/<key>/orbits.json (and its figures) and OUT/<key>/members.json of one job
    (experiments/orbit_studies.py CaseJob); rows: each member's sweep rows (both
    directions), in the job's member order. Returns each member's sweep jumps (as
    members.json holds them), in that order."""
    df = job.grid[2]
    folder = Path(out_dir) / job.key
    doc = orbits_document(result, rows[0])
    write_document(doc, folder, rows[0], figure=figure)
    members = [{"study": m.study, "label": m.label, "case": m.case, "value": m.value,
                "csv": m.csv, "sweep_jumps": sweep_jumps(r, doc, tol=df)}
               for m, r in zip(job.members, rows)]
    (folder / MEMBERS).write_text(json.dumps(
        {"key": job.key, "changed": job.changed, "max_period": job.max_period,
         "derived": doc.get("derived"), "members": members}, indent=1) + "\n")
    return [m["sweep_jumps"] for m in members]


def member_rows(job, studies_dir: str | Path) -> list:
    """Each member's sweep rows read back from DIR/studies (a run whose studies are not
    run again: reproduce --stage orbits)."""
    return [read_csv(Path(studies_dir) / m.csv) for m in job.members]


def case_record(result, jumps: list) -> dict:
    """A case's landmarks, its hysteresis ends and its jumps described (one member)."""
    return {"landmarks": marks.landmarks(result),
            "hysteresis": marks.hysteresis_ends(result, jumps),
            "jumps": [{**j, "text": marks.jump_text(j, result)} for j in jumps]}


CaseWritten = tuple        # (CaseJob, OrbitsResult, each member's sweep jumps): write_case's


def studies_summary(orbits_dir: str | Path, cases: Sequence[CaseWritten]) -> dict:
    """The summary (module docstring) of the cases written, OUT/summary.json."""
    studies: dict[str, dict] = {}
    for job, result, jumps in sorted(cases, key=lambda c: c[0].key):
        for m, member_jumps in zip(job.members, jumps):
            rec = {"value": m.value, "case": m.case, "key": job.key,
                   "max_period": job.max_period, **case_record(result, member_jumps)}
            study = studies.setdefault(m.study, {"label": m.label, "cases": []})
            study["cases"].append(rec)
    for study in studies.values():
        study["cases"].sort(key=lambda c: c["case"])
    summary = {"studies": studies}
    (Path(orbits_dir) / SUMMARY).write_text(json.dumps(summary, indent=1, allow_nan=False)
                                            + "\n")
    return summary
