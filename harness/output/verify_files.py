"""Verification reports: the table on the terminal, DIR/verify.json and DIR/verify.md."""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from harness.jsondata import jsonable
from harness.verification.tolerances import Report

HEADER = ("case", "quantity", "difference", "tolerance", "unit", "verdict")


def _rows(checks) -> list[tuple[str, ...]]:
    return [(c.case, c.quantity, f"{c.measured:.3g}", f"{c.tolerance:.3g}", c.unit, c.verdict)
            for c in checks]


def format_table(checks) -> str:
    rows = [HEADER] + _rows(checks)
    widths = [max(len(r[i]) for r in rows) for i in range(len(HEADER))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def summary(report: Report) -> str:
    failed = [c for c in report.checks if not c.passed]
    coexist = sum(c.coexisting for c in report.checks)
    return (f"verify {report.level}: {len(report.checks) - len(failed)}/{len(report.checks)} "
            f"checks pass, {len(failed)} fail"
            + (f" ({coexist} of the passing are COEXIST: own runs on coexisting attractors, "
               "the shadow checks hold)" if coexist else "")
            + f", {report.seconds:.1f} s")


def to_json(report: Report) -> dict:
    return {"level": report.level, "fmu": report.fmu, "passed": report.passed,
            "seconds": report.seconds,
            "checks": [{**asdict(c), "verdict": c.verdict} for c in report.checks],
            "cases": report.cases}


def to_markdown(report: Report) -> str:
    out = [f"# crossgear verify --{report.level}", "", f"FMU: `{report.fmu}`  ", summary(report),
           "", "| " + " | ".join(HEADER) + " | note |",
           "|" + "---|" * (len(HEADER) + 1)]
    for c, row in zip(report.checks, _rows(report.checks)):
        out.append("| " + " | ".join(row) + f" | {c.note} |")
    out += ["", "## Tolerances", ""]
    for key, t in report.cases["_tolerances"].items():
        out.append(f"- **{key}** ({t['value']:g}, {t['kind']}): {t['why']}")
    out += ["", "Chaotic points are compared by statistics over a long window, "
            "not point by point: trajectories on a separating branch diverge after a few "
            "periods whatever the solver tolerance. A shadow check starts the reference from "
            "the FMU's own state there; a COEXIST verdict marks an own-run difference that the "
            "shadow check explains (see chaotic_rms).", ""]
    return "\n".join(out)


def write_reports(report: Report, out_dir: str | Path) -> tuple[Path, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    j, m = out / "verify.json", out / "verify.md"
    j.write_text(json.dumps(jsonable(to_json(report), str), indent=2) + "\n")
    m.write_text(to_markdown(report))
    return j, m
