"""The derivation pipeline, one stage a module, each stage's output the next one's input:

1. `description` - the vehicle and bridge as data, checked;
2. `energies`    - `Ek`, `Ep`, `D` and the point loads `Q` in `n` modes;
3. `lagrange`    - one equation per coordinate (and `statics`, the static loads);
4. `outputs`     - the reported forces, accelerations and deflections;
5. `emit`        - CasADi functions, C source, header, serialized functions;
6. `latex`       - the equations as LaTeX and Markdown.

`derive_model` runs them all into one folder with a `manifest.json`, which is all the runtime
reads. The folder is written whole or not at all. Each stage logs its own time.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from importlib.metadata import version
from pathlib import Path

from derive import emit, energies, lagrange, latex, outputs, statics
from derive.description import KINDS, Vehicle, content_hash, load_vehicle, run_parameters
from runtime import defaults
from runtime.manifest import Files, Function, Manifest, rate_of
from runtime.manifest import Parameter as ManifestParameter

log = logging.getLogger("vbi.derive")
HERE = Path(__file__).parent
GENERATED = HERE.parent / "generated"
DEFAULT_MODELS = ("half4", "half6", "quarter", "truck2", "truck3", "truck5", "truck5g", "railcar")
DEFAULT_MODES = defaults.MODES


@contextmanager
def _stage(name: str, timings: dict[str, float]):
    start = time.perf_counter()
    yield
    timings[name] = time.perf_counter() - start
    log.info("%-12s %7.2f s", name, timings[name])


def versions() -> dict[str, str]:
    return {name: version(name) for name in ("sympy", "symengine", "casadi")}


def code_version() -> str:
    """Hash of the derivation code and the libraries it runs on."""
    digest = hashlib.sha256(json.dumps(versions(), sort_keys=True).encode())
    for path in sorted(HERE.glob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()[:16]


def model_name(vehicle: str, modes: int) -> str:
    return f"{vehicle}_n{modes}"


def derive_model(vehicle_ref: str | Path, modes: int, folder: Path) -> dict[str, float]:
    """Derive one model into `folder`; return the time of each stage (s)."""
    timings: dict[str, float] = {}
    with _stage("description", timings):
        vehicle = load_vehicle(vehicle_ref)
    with _stage("energies", timings):
        system = energies.build(vehicle, modes)
    with _stage("lagrange", timings):
        eqs = lagrange.equations(system)
        static = statics.static_forces(system)
    with _stage("outputs", timings):
        reported = outputs.outputs(system, eqs, static)
    folder.parent.mkdir(parents=True, exist_ok=True)
    # not ".<name>.": a folder named "model" would give ".model.c1x2..", and CasADi refuses a
    # path holding the name of the file it writes ("model.c")
    work = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        with _stage("emit", timings):
            emitted = emit.emit(system, eqs, static, reported)
            counts = emit.write(emitted, work)
        with _stage("latex", timings):
            (work / "eom.tex").write_text(latex.tex(system, eqs, static))
            (work / "EOM.md").write_text(latex.markdown(system, eqs, static))
        manifest = _manifest(vehicle, system, emitted, reported, counts)
        (work / "manifest.json").write_text(manifest.to_json())
        _replace(work, folder)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return timings


def _replace(work: Path, folder: Path) -> None:
    """Put `work` at `folder` in one rename; an older folder is moved aside first."""
    old = None
    if folder.exists():
        old = folder.with_name(f".{folder.name}.old.{os.getpid()}")
        folder.rename(old)
    try:
        work.rename(folder)
    except OSError:
        if not folder.exists():
            raise  # another process won the race otherwise, with the same content
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _manifest(vehicle: Vehicle, system: energies.System, emitted: emit.Emitted,
              reported: outputs.Reported, counts: dict[str, int]) -> Manifest:
    coords = tuple(c.name for c in system.coords)
    own = tuple(c.name for c in system.vehicle_coords)
    return Manifest(
        model=model_name(vehicle.name, system.modes), vehicle=vehicle.name,
        title=vehicle.title, modes=system.modes,
        hash=content_hash(vehicle, system.modes, code_version()), body=vehicle.body,
        coordinates=coords, vehicle_coordinates=tuple(c.name for c in system.vehicle_coords),
        state=own + tuple(rate_of(c) for c in own), contact_data=tuple(emitted.contact_data),
        contacts=tuple(k.name for k in vehicle.contacts),
        links=tuple(link.name for link in vehicle.links),
        parameters=tuple(ManifestParameter(p.name, p.value, p.unit, p.kind, KINDS[p.kind],
                                           p.text, scope)
                         for scope, group in (("vehicle", vehicle.parameters),
                                              ("run", run_parameters()))
                         for p in group),
        road=tuple(emitted.road), outputs=tuple(reported.info.values()),
        constants=tuple(emitted.constants),
        functions={name: Function(tuple(f.name_in()), tuple(f.name_out()), counts[name])
                   for name, f in emitted.functions.items()},
        files=Files(c="model.c", header="model.h", latex="eom.tex", markdown="EOM.md"),
        versions=versions())
