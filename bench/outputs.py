"""Today's numbers, recorded and compared: a redesign must not change any.

    python -m bench.outputs record DIR     # run the recorded jobs with this checkout into DIR
    python -m bench.outputs compare A B    # every number of A against B (relative 1e-12)

The jobs cover one crossing, an FE bridge, traffic (meeting, following), lift-off, load
spectra and spectra on a rough road, Monte Carlo over seeds, a lane sweep, a DAF sweep, a
parameter sweep and a route. Every CSV cell and every JSON number is compared; wall times,
versions and paths are not numbers of the physics and are skipped (`SKIPPED`). A file that
only one side has is reported, except the listing of a run's own files.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
from pathlib import Path

JOBS = {
    "crossing": ["simulate", "--vehicle", "half6", "--speed", "40km/h", "--modes", "4"],
    "fe": ["simulate", "--vehicle", "truck2", "--bridge", "twospan", "--speed", "20"],
    "traffic": ["simulate", "--scenario", "docs/examples/meeting.toml"],
    "twotrucks": ["simulate", "--scenario", "docs/examples/two_trucks.toml"],
    "liftoff": ["simulate", "--vehicle", "quarter", "--road", "E", "--speed", "20",
                "--lift-off"],
    "loads": ["simulate", "--vehicle", "truck2", "--road", "C", "--speed", "20",
              "--del-m", "3,5", "--spectrum"],
    "montecarlo": ["sweep", "--road", "C", "--seeds", "1:4", "--speeds", "10:30:10"],
    "lanes": ["sweep", "--vehicle", "half6", "--speeds", "2:70:2", "--modes", "4"],
    "daf": ["sweep", "--vehicle", "truck2", "--bridge", "twospan", "--speeds", "10:30:10",
            "--daf"],
    "vary": ["sweep", "--vehicle", "half6", "--vary", "m_s=900:3600:900", "--speed", "20"],
    "route": ["route", "docs/examples/route.toml"],
}
SKIPPED = {"compute_seconds", "seconds", "wall_seconds", "versions", "version", "path",
           "folder", "created", "elapsed", "engine_seconds", "cpu_seconds", "model_hash"}
IGNORED_FILES = {".vbi-outputs"}
RTOL = 1e-12


def record(folder: Path) -> int:
    root = Path(__file__).resolve().parent.parent
    failed = 0
    for name, argv in JOBS.items():
        out = folder / name
        command = [sys.executable, "-m", "runtime.cli", *argv, "--no-plots", "--out", str(out)]
        done = subprocess.run(command, cwd=root, capture_output=True, text=True)
        print(f"{name}: exit {done.returncode}")
        failed += done.returncode != 0
        if done.returncode:
            print(done.stderr, file=sys.stderr)
    return 1 if failed else 0


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= RTOL * max(abs(a), abs(b))


def _cells(a: str, b: str, where: str, faults: list[str]) -> None:
    x, y = _number(a), _number(b)
    if x is not None and y is not None:
        if not _close(x, y):
            faults.append(f"{where}: {a} != {b}")
    elif a != b:
        faults.append(f"{where}: {a!r} != {b!r}")


def _csv(a: Path, b: Path, faults: list[str]) -> None:
    rows_a = list(csv.reader(a.read_text().splitlines()))
    rows_b = list(csv.reader(b.read_text().splitlines()))
    if len(rows_a) != len(rows_b) or not rows_a:
        faults.append(f"{a.name}: {len(rows_a)} against {len(rows_b)} rows")
        return
    head_a, head_b = rows_a[0], rows_b[0]
    for side, missing in (("first", set(head_b) - set(head_a)),
                          ("second", set(head_a) - set(head_b))):
        if missing:
            faults.append(f"{a.name}: columns not in the {side}: {sorted(missing)}")
    shared = [c for c in head_a if c in head_b and c not in SKIPPED]
    where_a, where_b = ({c: i for i, c in enumerate(h)} for h in (head_a, head_b))
    for i, (ra, rb) in enumerate(zip(rows_a[1:], rows_b[1:], strict=True), start=2):
        for column in shared:
            _cells(ra[where_a[column]], rb[where_b[column]], f"{a.name} line {i} {column}",
                   faults)


def _json(a, b, where: str, faults: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key in SKIPPED:
                continue
            if key not in a or key not in b:
                faults.append(f"{where}.{key}: only on one side")
            else:
                _json(a[key], b[key], f"{where}.{key}", faults)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _json(x, y, f"{where}[{i}]", faults)
    elif isinstance(a, int | float) and isinstance(b, int | float) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if not _close(float(a), float(b)):
            faults.append(f"{where}: {a} != {b}")
    elif a != b and not (isinstance(a, str) and isinstance(b, str) and "/" in a + b):
        faults.append(f"{where}: {a!r} != {b!r}")


def compare(first: Path, second: Path) -> list[str]:
    """Every difference between two recorded folders, as lines."""
    faults: list[str] = []
    for job in sorted(p.name for p in first.iterdir() if p.is_dir()):
        names_a = {p.name for p in (first / job).iterdir()} - IGNORED_FILES
        names_b = {p.name for p in (second / job).iterdir()} - IGNORED_FILES \
            if (second / job).is_dir() else set()
        for name in sorted(names_a ^ names_b):
            side = "the first" if name in names_a else "the second"
            faults.append(f"{job}/{name}: only in {side}")
        for name in sorted(names_a & names_b):
            a, b, where = first / job / name, second / job / name, f"{job}/{name}"
            before = len(faults)
            if name.endswith(".csv"):
                _csv(a, b, faults)
            elif name.endswith(".json"):
                _json(json.loads(a.read_text()), json.loads(b.read_text()), where, faults)
            faults[before:] = [f if f.startswith(job) else f"{job}/{f}" for f in faults[before:]]
    return faults


def main(argv: list[str] | None = None) -> int:
    top = argparse.ArgumentParser(prog="python -m bench.outputs",
                                  description=__doc__.split("\n")[0])
    verbs = top.add_subparsers(dest="verb", required=True)
    verbs.add_parser("record").add_argument("folder", type=Path)
    cmp = verbs.add_parser("compare")
    cmp.add_argument("first", type=Path)
    cmp.add_argument("second", type=Path)
    args = top.parse_args(argv)
    if args.verb == "record":
        return record(args.folder)
    faults = compare(args.first, args.second)
    for line in faults[:200]:
        print(line)
    print(f"{len(faults)} differences" if faults else "every number agrees")
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main())
