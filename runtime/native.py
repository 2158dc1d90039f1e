"""The native engine: `rk4.c` and a model's `model.c` compiled into one shared library,
cached under a hash of the sources, the flags and the compiler, and called through ctypes.
ctypes lets go of the GIL during the call, so threads run crossings in parallel.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from runtime.engine import Integration, NonFiniteStateError
from runtime.model import Model, cache_root
from runtime.road import SampledRoad

RK4_SOURCE = Path(__file__).with_name("rk4.c")
# Compile options in one place; `$VBI_CFLAGS` replaces the optimisation flags.
BASE_FLAGS = ("-std=c99", "-fPIC", "-shared", "-Wall")
OPT_FLAGS = tuple(os.environ.get("VBI_CFLAGS", "-O2").split())


class CompilerMissingError(RuntimeError):
    """No C compiler on this machine."""


class _Road(ctypes.Structure):
    _fields_ = [("x_start", ctypes.c_double), ("dx", ctypes.c_double), ("n", ctypes.c_long),
                ("r", ctypes.POINTER(ctypes.c_double)), ("s", ctypes.POINTER(ctypes.c_double))]


class _Run(ctypes.Structure):
    _fields_ = [("p", ctypes.POINTER(ctypes.c_double)), ("i_v", ctypes.c_long),
                ("i_x0", ctypes.c_long), ("dt", ctypes.c_double), ("n_steps", ctypes.c_long),
                ("events", ctypes.POINTER(ctypes.c_double)), ("n_events", ctypes.c_long),
                ("x_init", ctypes.POINTER(ctypes.c_double)), ("road", _Road),
                ("states", ctypes.POINTER(ctypes.c_double)),
                ("outputs", ctypes.POINTER(ctypes.c_double)),
                ("peaks", ctypes.POINTER(ctypes.c_double)),
                ("dips", ctypes.POINTER(ctypes.c_long)),
                ("fail_t", ctypes.c_double), ("fail_i", ctypes.c_long)]


@cache
def compiler() -> str | None:
    """The system C compiler: `$CC`, else `cc`, else `gcc`; None if there is none. Looked up
    once: every run asks, and a search of PATH costs more than a short crossing's setup."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def _compiler_id(cc: str) -> str:
    return subprocess.run([cc, "--version"], capture_output=True, text=True).stdout


@cache
def library(folder: Path) -> ctypes.CDLL:
    """The compiled model in `folder`, building it into the cache on first use."""
    cc = compiler()
    if cc is None:
        raise CompilerMissingError("no C compiler found (set $CC)")
    sources = [RK4_SOURCE, folder / "model.c", folder / "model.h"]
    flags = (*BASE_FLAGS, *OPT_FLAGS)
    digest = hashlib.sha256(_compiler_id(cc).encode() + " ".join(flags).encode())
    for path in sources:
        digest.update(path.read_bytes())
    target = cache_root() / "native" / f"{folder.name}_{digest.hexdigest()[:16]}.so"
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        # Built under a private name and renamed into place: two processes compiling the
        # same model at once each rename a whole library, never a half-written one.
        fd, partial = tempfile.mkstemp(suffix=".so", dir=target.parent)
        os.close(fd)
        try:
            subprocess.run([cc, *flags, f"-I{folder}", str(RK4_SOURCE),
                            str(folder / "model.c"), "-o", partial, "-lm"],
                           check=True, capture_output=True, text=True)
            os.replace(partial, target)
        except subprocess.CalledProcessError as err:
            raise RuntimeError(f"compiling {folder.name} failed:\n{err.stderr}") from None
        finally:
            if os.path.exists(partial):
                os.unlink(partial)
    lib = ctypes.CDLL(str(target))
    lib.vbi_integrate_many.argtypes = [ctypes.POINTER(_Run), ctypes.c_long,
                                       ctypes.POINTER(ctypes.c_int)]
    lib.vbi_integrate_many.restype = None
    return lib


def _pointer(array: np.ndarray | None, kind=ctypes.c_double):
    return None if array is None else array.ctypes.data_as(ctypes.POINTER(kind))


# One crossing for `integrate_many`: parameters, steps, road, event times (s).
Case = tuple[np.ndarray, int, SampledRoad | None, tuple[float, ...]]


def integrate(model: Model, p: np.ndarray, dt: float, n_steps: int,
              road: SampledRoad | None, keep_series: bool,
              events: tuple[float, ...] = ()) -> Integration:
    """Run `n_steps` RK4 steps from rest in native code, split at the `events` (s)."""
    return integrate_many(model, [(p, n_steps, road, events)], dt, keep_series)[0]


def integrate_many(model: Model, cases: list[Case], dt: float,
                   keep_series: bool) -> list[Integration]:
    """Several crossings in one native call, without the GIL; the first that failed raises."""
    lib = library(model.folder.resolve())
    prepared = [_prepare(model, p, dt, n_steps, road, keep_series, events)
                for p, n_steps, road, events in cases]
    runs = (_Run * len(prepared))(*(run for run, _, _ in prepared))
    status = (ctypes.c_int * len(prepared))()
    lib.vbi_integrate_many(runs, len(prepared), status)
    for code, run in zip(status, runs, strict=True):
        if code == 1:
            raise NonFiniteStateError(run.fail_t, model.state[run.fail_i])
        if code:
            raise RuntimeError(f"the native engine failed with status {code}")
    return [integration for _, integration, _ in prepared]


def _prepare(model: Model, p: np.ndarray, dt: float, n_steps: int,
             road: SampledRoad | None, keep_series: bool,
             events: tuple[float, ...]) -> tuple[_Run, Integration, list[np.ndarray]]:
    """The run structure, the arrays it fills, and every array it points into (kept alive
    until the call returns)."""
    n_x, n_y = len(model.state), len(model.outputs)
    p = np.ascontiguousarray(p, dtype=float)
    x_init = np.zeros(n_x)
    states = np.empty((n_steps + 1, n_x)) if keep_series else None
    outputs = np.empty((n_steps + 1, n_y)) if keep_series else None
    peaks = np.empty((n_y, 4))
    dips = np.zeros(n_y, dtype=np.int_)
    held = [p, x_init]
    road_struct = _Road(0.0, 1.0, 0, None, None)
    if road is not None:
        r, s = np.ascontiguousarray(road.r, float), np.ascontiguousarray(road.s, float)
        road_struct = _Road(road.x_start, road.dx, len(r), _pointer(r), _pointer(s))
        held += [r, s]
    names = model.parameter_names
    times = np.array(events, dtype=float)
    held.append(times)
    run = _Run(_pointer(p), names.index("v"), names.index("x0"), dt, n_steps,
               _pointer(times), len(times), _pointer(x_init), road_struct, _pointer(states),
               _pointer(outputs), _pointer(peaks), _pointer(dips, ctypes.c_long), 0.0, -1)
    return run, Integration(states, outputs, peaks, dips), held
