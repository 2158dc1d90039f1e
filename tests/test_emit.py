"""The emitted code against the SymPy expressions it came from.

A model is derived into a temporary folder with `derive_model`; its `model.c` is compiled with
gcc and called through ctypes with CasADi's C calling convention, and its serialized
`*.casadi` functions are loaded back. Both must agree with the SymPy expressions evaluated
directly in high precision (mpmath), with the contact data (mode shapes and slopes at the
contacts, positions, on-bridge flags, speed) and the road inputs put in by hand: those of the
analytic simply supported beam (MODEL.md) under contacts placed on and off it.
"""

from __future__ import annotations

import ctypes
import json
import math
import shutil
import subprocess
from types import SimpleNamespace
from typing import NamedTuple

import casadi as ca
import mpmath
import numpy as np
import pytest
import sympy as sp

from derive import energies, lagrange, outputs, statics
from derive.compiler import derive_model
from derive.description import Parameter, load_vehicle, run_parameters
from derive.emit import contact_data, modal_loads
from derive.symbols import (
    ACCELERATION,
    SPEED,
    ModeShape,
    ModeSlope,
    Road,
    RoadSlope,
    on_bridge,
    position,
    touching,
)

RTOL = 1e-12
MODELS = (("half6", 4), ("quarter", 3), ("truck3", 2), ("truck5", 2), ("truck5g", 1),
          ("railcar", 1), ("hslm-a1", 2))
# -Wunused-parameter is switched off: CasADi's generated functions take (iw, w, mem) whether
# they use them or not, so `-Wall -Wextra -Werror` alone rejects the generated model.c.
CFLAGS = ["-std=c99", "-Wall", "-Werror", "-Wextra", "-Wno-unused-parameter", "-O1", "-fPIC",
          "-shared"]
# The bridge and motion the samples are drawn around: MODEL.md's Table 1 span and 40 km/h.
SPAN, SPEED_VALUE = 100.0, 40 / 3.6   # m, m/s

Pointer = ctypes.POINTER(ctypes.c_double)
IntPointer = ctypes.POINTER(ctypes.c_longlong)


class CFunction:
    """One CasADi-generated C function, `int f(const double**, double**, long long*, double*,
    int)`, with its work sizes from `f_work`."""

    def __init__(self, lib: ctypes.CDLL, name: str):
        self.f = getattr(lib, name)
        self.f.restype = ctypes.c_int
        self.f.argtypes = [ctypes.POINTER(Pointer), ctypes.POINTER(Pointer), IntPointer,
                           Pointer, ctypes.c_int]
        work = getattr(lib, f"{name}_work")
        work.restype = ctypes.c_int
        work.argtypes = [IntPointer] * 4
        sizes = [ctypes.c_longlong() for _ in range(4)]
        assert work(*(ctypes.byref(s) for s in sizes)) == 0
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (s.value for s in sizes)
        for suffix, restype in (("_n_in", ctypes.c_longlong), ("_n_out", ctypes.c_longlong),
                                ("_checkout", ctypes.c_int), ("_sparsity_in", IntPointer),
                                ("_sparsity_out", IntPointer)):
            getattr(lib, name + suffix).restype = restype
        getattr(lib, f"{name}_sparsity_in").argtypes = [ctypes.c_longlong]
        getattr(lib, f"{name}_sparsity_out").argtypes = [ctypes.c_longlong]
        getattr(lib, f"{name}_release").argtypes = [ctypes.c_int]
        self.lib, self.name = lib, name
        self.n_in = getattr(lib, f"{name}_n_in")()
        self.n_out = getattr(lib, f"{name}_n_out")()
        self.shape_in = [self._shape("in", i) for i in range(self.n_in)]
        self.shape_out = [self._shape("out", i) for i in range(self.n_out)]

    def _shape(self, kind: str, i: int) -> tuple[int, int]:
        sp_ = getattr(self.lib, f"{self.name}_sparsity_{kind}")(i)
        rows, cols, dense = sp_[0], sp_[1], sp_[2]
        assert dense == 1, f"{self.name} {kind}put {i} is not dense"
        return rows, cols

    def __call__(self, *inputs) -> list[np.ndarray]:
        assert len(inputs) == self.n_in
        args = [np.ascontiguousarray(np.atleast_1d(x), dtype=np.float64) for x in inputs]
        for a, (rows, cols) in zip(args, self.shape_in, strict=True):
            assert a.size == rows * cols
        outs = [np.full(rows * cols, np.nan) for rows, cols in self.shape_out]
        arg = (Pointer * max(self.sz_arg, 1))()
        res = (Pointer * max(self.sz_res, 1))()
        for i, a in enumerate(args):
            arg[i] = a.ctypes.data_as(Pointer)
        for i, o in enumerate(outs):
            res[i] = o.ctypes.data_as(Pointer)
        iw = (ctypes.c_longlong * max(self.sz_iw, 1))()
        w = (ctypes.c_double * max(self.sz_w, 1))()
        mem = getattr(self.lib, f"{self.name}_checkout")()
        try:
            assert self.f(arg, res, iw, w, mem) == 0
        finally:
            getattr(self.lib, f"{self.name}_release")(mem)
        return outs


def call_serialized(f: ca.Function, *inputs) -> list[np.ndarray]:
    """A loaded CasADi function's results as flat arrays, one per output."""
    args = [ca.DM(np.reshape(np.asarray(x, dtype=float), (-1, 1))) for x in inputs]
    return [np.array(out, dtype=float).ravel() for out in f.call(args)]


class Sample(NamedTuple):
    """The inputs of `vbi_f`: vehicle state, modal state, road, parameters, contact data."""

    xv: np.ndarray
    e: np.ndarray
    r: np.ndarray
    p: np.ndarray
    s: np.ndarray


def offsets(vehicle: str) -> dict[str, sp.Expr]:
    """Axle offsets from the vehicle's reference point, as the description gives them."""
    return {k.name: k.offset for k in load_vehicle(vehicle).contacts}


def accelerations(eqs) -> dict[sp.Symbol, sp.Expr]:
    """`q''` of every coordinate in SymPy: each row alone where the mass matrix is diagonal,
    the coupled rows by inverting their block (small: a joint couples three coordinates)."""
    out = {}
    coupled = [e for e in eqs if e.coupled]
    for e in eqs:
        if not e.coupled:
            out[e.coord.ddq] = e.acceleration()
    if coupled:
        mass = lagrange.mass_matrix(tuple(coupled))
        free = sp.Matrix([e.free() for e in coupled])
        solved = mass.LUsolve(free)
        out.update({e.coord.ddq: value for e, value in zip(coupled, solved, strict=True)})
    return out


def stiffness_solution(method, params: list[sp.Symbol]):
    """`p -> {name: force}`: the stiffness method solved numerically in mpmath at 40 digits,
    from the matrices the derivation hands the emitter."""
    matrices = sp.lambdify(params, [method.B, sp.Matrix(method.k), method.load],
                           modules="mpmath")

    def solve(p_) -> dict[str, mpmath.mpf]:
        with mpmath.workdps(40):
            B, k, load = (mpmath.matrix(m.tolist()) for m in matrices(*p_))
            K = B.T * mpmath.diag(k) * B
            springs = mpmath.diag(k) * B * mpmath.lu_solve(K, load)
            return {name: springs[i] for i, name in enumerate(method.names)}

    return solve


def reference_inputs(system) -> SimpleNamespace:
    """The symbols the reference takes, in the order of the emitted functions' vectors: a
    plain symbol for every mode shape and slope at a contact and for every road input."""
    contacts = [k.name for k in system.vehicle.contacts]
    data = {entry: entry if entry.is_Symbol else sp.Dummy(name)
            for entry, name in contact_data(system).items()}
    road = {}
    for k in contacts:
        road[Road(position(k))] = sp.Symbol(f"r_{k}")
        road[RoadSlope(position(k))] = sp.Symbol(f"dr_{k}")
    own, modal = system.vehicle_coords, system.modal_coords
    return SimpleNamespace(
        xv=[c.q for c in own] + [c.dq for c in own], e=[c.q for c in modal] + [c.dq for c in modal],
        r=list(road.values()), p=list(system.params.values()), s=list(data.values()),
        functions={f: sym for f, sym in {**data, **road}.items() if f is not sym})


def sympy_reference(system, static, exprs: list[sp.Expr]):
    """`Sample -> values` from the SymPy expressions, evaluated with mpmath at 40 digits; the
    mode shapes and slopes at the contacts, the positions, flags and speed are the sample's
    contact data, the road heights and slopes its road inputs."""
    symbols = reference_inputs(system)
    matrix = sp.Matrix(exprs).xreplace(symbols.functions)
    assert not matrix.atoms(sp.Function), matrix.atoms(sp.Function)
    if static.solve is None:
        matrix = matrix.xreplace({sp.Symbol(name): e for name, e in static.forces.items()
                                  if name.startswith("f_c")})
        solved_names = []
    else:
        solved_names = list(static.solve.names)
    forces = [sp.Symbol(name) for name in solved_names]
    inputs = [*symbols.xv, *symbols.e, *symbols.r, *symbols.p, *symbols.s, *forces]
    assert matrix.free_symbols <= set(inputs), matrix.free_symbols - set(inputs)
    f = sp.lambdify(inputs, list(matrix), modules="mpmath", dummify=True)
    solve = stiffness_solution(static.solve, symbols.p) if static.solve else (lambda p_: {})

    def evaluate(x: Sample) -> np.ndarray:
        with mpmath.workdps(40):
            springs = solve(x.p)
            values = f(*x.xv, *x.e, *x.r, *x.p, *x.s, *(springs[n] for n in solved_names))
            return np.array([float(val) for val in values])

    return evaluate


def contact_loads(system, reported) -> list[sp.Expr]:
    """`Q_i = - sum_k F_ck phi_i(xi_k)`: the tire forces (compression positive, Eq. 8) pressing
    on mode i at the contacts, MODEL.md's point loads with their dynamic part."""
    return [-sp.Add(*(reported[f"F_c{k.name}"] * ModeShape(i, system.positions[k.name])
                      for k in system.vehicle.contacts))
            for i in range(1, system.modes + 1)]


@pytest.fixture(scope="module", params=MODELS, ids=lambda m: f"{m[0]}_n{m[1]}")
def model(request, tmp_path_factory):
    vehicle, modes = request.param
    folder = tmp_path_factory.mktemp("emit") / f"{vehicle}_n{modes}"
    derive_model(vehicle, modes, folder)
    system = energies.build(load_vehicle(vehicle), modes)
    eqs = lagrange.equations(system)
    static = statics.static_forces(system)
    reported = outputs.outputs(system, eqs, static)
    manifest = json.loads((folder / "manifest.json").read_text())
    constants = {**static.forces, **{f"offset_{k}": o for k, o in offsets(vehicle).items()}}
    own = system.vehicle_coords
    acc = accelerations(eqs[:len(own)])
    exprs = {
        "vbi_f": ([c.dq for c in own] + [acc[c.ddq] for c in own]
                  + modal_loads(system, eqs)),
        "vbi_out": [reported[name].xreplace(acc) for name in output_names(manifest)],
        "vbi_const": [constants[name] for name in manifest["constants"]],
        "contact_loads": contact_loads(system, reported),
    }
    return SimpleNamespace(
        vehicle=vehicle, modes=modes, folder=folder, system=system, manifest=manifest,
        statics=static, outputs=reported, exprs=exprs,
        reference={name: sympy_reference(system, static, e) for name, e in exprs.items()})


def output_names(manifest: dict) -> list[str]:
    return [o["name"] for o in manifest["outputs"]]


@pytest.fixture(scope="module")
def library(model):
    """model.c compiled into a shared library (gcc, warnings as errors)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found")
    so = model.folder.parent / f"{model.folder.name}.so"
    run = subprocess.run([gcc, *CFLAGS, str(model.folder / "model.c"), "-o", str(so), "-lm"],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0, f"gcc failed:\n{run.stderr}"
    assert run.stderr == "", run.stderr
    return ctypes.CDLL(str(so))


def beam_at(x: float, L: float, modes: int) -> tuple[np.ndarray, np.ndarray]:
    """`phi_i(x) = sqrt(2/L) sin(i pi x/L)` and its slope on the deck [0, L], zero off it."""
    if not 0.0 <= x <= L:
        return np.zeros(modes), np.zeros(modes)
    wave = np.arange(1, modes + 1) * math.pi / L
    return math.sqrt(2 / L) * np.sin(wave * x), math.sqrt(2 / L) * wave * np.cos(wave * x)


def contact_values(system, L: float, xi: dict[str, float], speed: float,
                   accel: float) -> np.ndarray:
    """The contact data `s` of contacts at `xi` (m) moving at `speed` (m/s), the vehicle
    accelerating forward at `accel` (m/s^2), over a simply supported beam of span `L` (m), in
    `derive.emit.contact_data`'s order."""
    shapes = {k: beam_at(x, L, system.modes) for k, x in xi.items()}
    values = {}
    for k, x in xi.items():
        for i in range(1, system.modes + 1):
            values[ModeShape(i, position(k))] = shapes[k][0][i - 1]
            values[ModeSlope(i, position(k))] = shapes[k][1][i - 1]
        values[position(k)] = x
        values[on_bridge(k)] = 1.0 if 0.0 <= x <= L else 0.0
    values.update({touching(k.name): 1.0 for k in system.vehicle.contacts if k.wheel})
    values[SPEED] = speed
    values[ACCELERATION] = accel
    return np.array([values[entry] for entry in contact_data(system)])


def perturbed(q: Parameter, rng: np.random.Generator) -> float:
    """A parameter's default times a factor in [0.6, 1.4]; a damping that is zero by default
    (the railcar's Hertz contact) one in [1e4, 1e5] N s/m instead, so that its terms (the
    contact speed's among them) are exercised too."""
    if q.value == 0.0 and q.kind == "damping":
        return rng.uniform(1e4, 1e5)
    if q.value == 0.0 and q.kind == "height":  # the load transfer, off by default
        return rng.uniform(0.5, 2.0)
    return q.value * rng.uniform(0.6, 1.4)


@pytest.fixture(scope="module")
def samples(model):
    """Random samples: parameters perturbed from the defaults, convective 0 and 1, a span
    around Table 1's, contacts moving either way from before the bridge to after it; and the
    front axle exactly on the left support first."""
    manifest, system = model.manifest, model.system
    rng = np.random.default_rng(len(manifest["state"]) + len(manifest["contact_data"]))
    defaults = load_vehicle(model.vehicle).parameters + run_parameters()
    names = list(system.params)
    assert [q["name"] for q in manifest["parameters"]] == names
    assert manifest["contact_data"] == list(contact_data(system).values())
    symbols = reference_inputs(system)
    assert manifest["state"] == [str(x) for x in symbols.xv]
    assert manifest["road"] == [str(x) for x in symbols.r]
    size, modes = len(manifest["state"]), manifest["modes"]
    out = []
    count = 25 if model.vehicle in ("half6", "quarter", "hslm-a1") else 8
    for j in range(count):
        p = {q.name: perturbed(q, rng) for q in defaults}
        p["convective"] = float(j % 2)
        L, speed = SPAN * rng.uniform(0.6, 1.4), SPEED_VALUE * rng.uniform(0.2, 3.0)
        # contact k at u + direction * offset_k; both directions at both ends of the road,
        # with and without the convective terms
        direction = -1.0 if j % 4 in (1, 2) else 1.0
        arms = {k: direction * float(o.xreplace({sp.Symbol(n): p[n] for n in p}))
                for k, o in offsets(model.vehicle).items()}
        lo, hi = -15.0 - max(arms.values()), L + 15.0 - min(arms.values())
        u = lo + (j + rng.uniform(0.1, 0.9)) * (hi - lo) / count  # stratified: all on and off
        if j == 0:  # front axle at xi_1 = 0 exactly
            u = -arms[system.vehicle.contacts[0].name]
        xi = {k: u + arm for k, arm in arms.items()}
        xv = rng.normal(0.0, 0.01, size) * np.r_[np.ones(size // 2), 10 * np.ones(size // 2)]
        e = rng.normal(0.0, 0.01, 2 * modes) * np.r_[np.ones(modes), 10 * np.ones(modes)]
        r = rng.normal(0.0, 0.01, len(manifest["road"]))
        out.append(Sample(xv, e, r, np.array([p[name] for name in names]),
                          contact_values(system, L, xi, direction * speed,
                                         rng.normal(0.0, 3.0))))
    return out


def groups(name: str, manifest: dict) -> list[str]:
    """A label per component of function `name`'s results, one after the other: components
    of one label are of one physical quantity (rates, vehicle accelerations, modal loads;
    outputs by unit; forces, offsets), whose largest magnitude is the scale of the terms
    summed in each of them."""
    if name == "vbi_const":
        return ["m" if c.startswith("offset_") else "N" for c in manifest["constants"]]
    if name == "vbi_out":
        return [o["unit"] for o in manifest["outputs"]]
    own = len(manifest["vehicle_coordinates"])
    return ["rate"] * own + ["vehicle"] * own + ["modal"] * manifest["modes"]


def assert_agree(got, ref: np.ndarray, what: str, labels: list[str], rtol: float = RTOL):
    """To RTOL relative to each component, or to its quantity's largest magnitude where the
    component is a small difference of large terms (a coupled acceleration, say): rounding
    is relative to the terms, not to what is left of them. `got` may be a list of results,
    compared one after the other."""
    got = np.concatenate([np.asarray(g, dtype=float).ravel() for g in got])
    assert got.shape == ref.shape, f"{what}: {got.size} values, expected {ref.size}"
    err = np.abs(got - ref)
    labels = np.array(labels)
    scale = np.array([np.abs(ref[labels == label]).max() for label in labels])
    bad = ~(err <= rtol * np.maximum(np.abs(ref), scale))  # a NaN is bad too
    assert not bad.any(), f"{what}: components {np.flatnonzero(bad)}: got {got[bad]}, " \
                          f"expected {ref[bad]} (relative {err[bad] / np.abs(ref[bad])})"


ARGS = {"vbi_f": tuple, "vbi_out": tuple, "vbi_const": lambda x: (x.p,)}


def tolerance(model, name: str) -> float:
    """RTOL, but for the constants of a vehicle whose static loads come from the stiffness
    method: a linear solve rounds to about cond(B^T k B) eps, and the trucks' tire and
    suspension springs (MN/m against a 20 t body's pitch) make that condition 1e3-1e4."""
    return 1e-10 if name == "vbi_const" and model.statics.solve is not None else RTOL


@pytest.mark.parametrize("name", ["vbi_f", "vbi_out", "vbi_const"])
def test_c_code_equals_sympy(model, library, samples, name):
    f = CFunction(library, name)
    assert f.n_out == len(model.manifest["functions"][name]["outputs"])
    for j, x in enumerate(samples):
        got = f(*ARGS[name](x))
        assert_agree(got, model.reference[name](x), f"C {name} at sample {j}",
                     groups(name, model.manifest), tolerance(model, name))


@pytest.mark.parametrize("name", ["vbi_f", "vbi_out", "vbi_const"])
def test_serialized_function_equals_sympy(model, samples, name):
    f = ca.Function.load(str(model.folder / f"{name}.casadi"))
    assert f.name_in() == model.manifest["functions"][name]["inputs"]
    assert f.name_out() == model.manifest["functions"][name]["outputs"]
    assert f.n_instructions() == model.manifest["functions"][name]["instructions"]
    for j, x in enumerate(samples):
        got = call_serialized(f, *ARGS[name](x))
        assert_agree(got, model.reference[name](x), f"casadi {name} at sample {j}",
                     groups(name, model.manifest), tolerance(model, name))


def test_modal_loads_are_the_tire_forces_on_the_modes(model, samples):
    """The SymPy modal loads the emitter takes out of the modes' equations are the reported
    contact forces pressing on the modes, `Q_i = - sum_k F_ck phi_i(xi_k)`."""
    modal = slice(2 * len(model.manifest["vehicle_coordinates"]), None)
    for j, x in enumerate(samples):
        assert_agree([model.reference["vbi_f"](x)[modal]], model.reference["contact_loads"](x),
                     f"modal loads at sample {j}", ["modal"] * model.modes)


def test_c_interface(model, library):
    """Sizes in the compiled code match the manifest; CasADi's int and real are 64 bit."""
    library.model_casadi_int_size.restype = ctypes.c_int
    library.model_casadi_real_size.restype = ctypes.c_int
    assert library.model_casadi_int_size() == ctypes.sizeof(ctypes.c_longlong)
    assert library.model_casadi_real_size() == ctypes.sizeof(ctypes.c_double)
    sizes, n = model.manifest["sizes"], model.manifest["modes"]
    assert sizes["state"] == 2 * len(model.manifest["vehicle_coordinates"])
    # shapes and slopes per contact and mode, positions and flags per contact, touch flags
    # per tire, speed and acceleration
    tires = [name for name in model.manifest["contact_data"] if name.startswith("touch_")]
    assert sizes["contact_data"] == 2 * n * len(model.manifest["contacts"]) \
        + 2 * len(model.manifest["contacts"]) + len(tires) + 2
    column = {name: (size, 1) for name, size in
              {**sizes, "modal_state": 2 * n, "modes": n}.items()}
    inputs = [column[k] for k in ("state", "modal_state", "road", "parameters", "contact_data")]
    f, out = CFunction(library, "vbi_f"), CFunction(library, "vbi_out")
    const, pre = CFunction(library, "vbi_const"), CFunction(library, "vbi_pre")
    at_time, fg, fyg = (CFunction(library, name) for name in ("vbi_time", "vbi_fg", "vbi_fyg"))
    assert f.shape_in == out.shape_in == inputs
    assert f.shape_out == [column["state"], column["modes"]]
    assert out.shape_out == [column["outputs"]]
    assert const.shape_in == pre.shape_in == [column["parameters"]]
    assert const.shape_out == [column["constants"]]
    (k,) = pre.shape_out
    assert at_time.shape_in == [column["parameters"], k, column["contact_data"]]
    (g,) = at_time.shape_out
    assert fg.shape_in == fyg.shape_in == [*inputs, k, g]
    assert fg.shape_out == f.shape_out
    assert fyg.shape_out == [*f.shape_out, column["outputs"]]


def test_samples_cover_both_sides_of_every_support(model, samples):
    """The inputs put every axle on and off the bridge, and one exactly on the left support;
    the mode shapes and slopes at a contact vanish exactly while it is off the deck (on it,
    a slope is not zero where a shape is, at the supports)."""
    f = ca.Function.load(str(model.folder / "vbi_out.casadi"))
    names = output_names(model.manifest)
    layout = model.manifest["contact_data"]
    seen = set()
    for x in samples:
        (y,) = call_serialized(f, *x)
        seen |= {(name, y[names.index(name)]) for name in names if name.startswith("on_")}
        for k in model.manifest["contacts"]:
            shapes = x.s[[layout.index(f"{kind}_{i}({k})") for kind in ("phi", "dphi")
                          for i in range(1, model.modes + 1)]]
            assert (x.s[layout.index(f"on_{k}")] == 0.0) == (not shapes.any())
    assert seen == {(f"on_{k}", v) for k in model.manifest["contacts"] for v in (0.0, 1.0)}
    (y,) = call_serialized(f, *samples[0])
    assert (y[names.index("xi_1")], y[names.index("on_1")]) == (0.0, 1.0)


def test_hoisted_functions_equal_sympy(model, library, samples):
    """`vbi_fg` and `vbi_fyg` fed with `vbi_pre(p)` and `vbi_time(p, k, s)` (what the time
    loop calls), in C and serialized, equal the SymPy state derivative, modal loads and
    outputs."""
    names = ("vbi_pre", "vbi_time", "vbi_fg", "vbi_fyg")
    compiled = [CFunction(library, n) for n in names]
    loaded = [ca.Function.load(str(model.folder / f"{n}.casadi")) for n in names]
    for n, f in zip(names, loaded, strict=True):
        assert f.name_in() == model.manifest["functions"][n]["inputs"]
    serialized = [lambda *a, f=f: call_serialized(f, *a) for f in loaded]
    state, out = groups("vbi_f", model.manifest), groups("vbi_out", model.manifest)
    for j, x in enumerate(samples):
        ref_f, ref_y = model.reference["vbi_f"](x), model.reference["vbi_out"](x)
        for kind, (pre, at_time, fg, fyg) in (("C", compiled), ("casadi", serialized)):
            (k,) = pre(x.p)
            (g,) = at_time(x.p, k, x.s)
            xvdot, loads, y = fyg(*x, k, g)
            assert_agree(fg(*x, k, g), ref_f, f"{kind} vbi_fg at sample {j}", state)
            assert_agree([xvdot, loads], ref_f, f"{kind} vbi_fyg (xvdot, Q) at sample {j}",
                         state)
            assert_agree([y], ref_y, f"{kind} vbi_fyg y at sample {j}", out)
