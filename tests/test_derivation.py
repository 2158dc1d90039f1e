"""The derived equations of motion against an independent model assembled by hand.

The reference below is written from MODEL.md alone, with numpy: every spring and damper is
`k b b^T` (`c b b^T`) with `b` the incidence vector of its stretch over the coordinates
`q = [vehicle..., eta_1..eta_n]`; a tire's stretch is `y_t - H sum_i phi_i(xi) eta_i - r(xi)`
and its rate carries the convective terms `-v H sum_i phi_i'(xi) eta_i - v r'(xi)` (both
times `convective`). The bridge adds `mu`, `c`, `EI (i pi/L)^4` per mode, and the static axle
loads press on it as point loads `-H f_c phi_i(xi)`.

The derived model knows neither bridge nor motion: the test hands it the contact data `s` (its
own analytic beam's `phi_i`, `phi_i'` at each contact, zero off the deck `[0, L]`, the
positions, the on-flags and the speed `v`) and the bridge's modal data `b = [N, C, Pi]`.
"""

from __future__ import annotations

from functools import cache
from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pytest

from derive import emit, energies, lagrange, outputs, statics
from derive.description import load_vehicle, run_parameters

RTOL = 1e-10
VEHICLES = ("half4", "half6", "quarter", "truck5")
MODES = (1, 4, 7)
# The analytic bridge and the speed, MODEL.md Table 1 (and its 40 km/h): the test's own
# values, not parameters of the derived model.
BRIDGE = {"L": 100.0, "E": 207e9, "I": 0.174, "mu": 20000.0, "c": 1750.0, "v": 40 / 3.6}
# The test's runtime data besides the bridge: the vehicle's forward acceleration (m/s^2).
MOTION = {"a_fwd": 0.0}


@cache
def description(vehicle: str):
    """The vehicle's description, read once (the samples ask for it often)."""
    return load_vehicle(vehicle)


@cache
def _derive(vehicle: str, modes: int) -> SimpleNamespace:
    system = energies.build(description(vehicle), modes)
    eqs = lagrange.equations(system)
    static = statics.static_forces(system)
    reported = outputs.outputs(system, eqs, static)
    emitted = emit.emit(system, eqs, static, reported)
    return SimpleNamespace(system=system, eqs=eqs, statics=static, outputs=reported,
                           emitted=emitted)


@pytest.fixture(scope="module")
def derived():
    """`derived(vehicle, modes)`: system, equations, statics, outputs and emitted CasADi
    functions of one model, derived in memory once."""
    return _derive


# --- the hand model ---------------------------------------------------------------------------

def static_loads(vehicle: str, p: dict) -> dict[str, float]:
    """Static axle loads f_ck: Eq. 5a-b (half6), the same without seats (half4), the whole
    weight on the one wheel (quarter), the stiffness method (truck5)."""
    g = p["g"]
    if vehicle == "truck5":
        return truck5_static_loads(p)
    if vehicle == "quarter":
        return {"1": (p["m_s"] + p["m_t1"]) * g}
    a1, a2 = p["a1"], p["a2"]
    span = a1 + a2
    f1 = p["m_t1"] + p["m_s"] * a2 / span
    f2 = p["m_t2"] + p["m_s"] * a1 / span
    if vehicle == "half6":
        d1, d2 = p["d1"], p["d2"]
        f1 += p["m_d"] * (a2 + d1) / span + p["m_p"] * (a2 - d2) / span
        f2 += p["m_d"] * (a1 - d1) / span + p["m_p"] * (a1 + d2) / span
    return {"1": f1 * g, "2": f2 * g}


def truck5_layout(p: dict):
    """The tractor-semitrailer with the pin eliminated by hand: the trailer's bounce is
    `y_r = y_s - d_f theta_s - d_k theta_r` (its kingpin, d_k ahead of its centre of mass, at
    the height of the fifth wheel, d_f behind the tractor's), so a trailer point at arm `b`
    moves by `y_s - d_f theta_s + (b - d_k) theta_r` and the mass matrix couples the three."""
    coords = ["y_s", "theta_s", "theta_r", "y_t1", "y_t2", "y_t3", "y_t4", "y_t5"]
    d_f, d_k = p["d_f"], p["d_k"]
    M = np.diag([p["m_s"], p["J_s"], p["J_r"], *(p[f"m_t{i}"] for i in range(1, 6))])
    trailer = np.array([1.0, -d_f, -d_k, 0, 0, 0, 0, 0])  # d y_r / d q
    M += p["m_r"] * np.outer(trailer, trailer)
    links = [(p["k_s1"], p["c_s1"], {"y_s": 1.0, "theta_s": p["a1"], "y_t1": -1.0}),
             (p["k_s2"], p["c_s2"], {"y_s": 1.0, "theta_s": -p["a2"], "y_t2": -1.0})]
    tires = [("1", "y_t1", p["k_t1"], p["c_t1"], p["a1"]),
             ("2", "y_t2", p["k_t2"], p["c_t2"], -p["a2"])]
    for i in (3, 4, 5):
        arm = -p[f"a{i}"]
        links.append((p[f"k_s{i}"], p[f"c_s{i}"],
                      {"y_s": 1.0, "theta_s": -d_f, "theta_r": arm - d_k, f"y_t{i}": -1.0}))
        tires.append((str(i), f"y_t{i}", p[f"k_t{i}"], p[f"c_t{i}"], -d_f - d_k + arm))
    return coords, M, links, tires


def truck5_static_loads(p: dict) -> dict[str, float]:
    """The stiffness method by hand: springs in series through the links, `s = k B q` with
    `B^T k B q = G` and G the weights (the trailer's through the pin, on y_s and the pitches)."""
    coords, _, links, tires = truck5_layout(p)
    index = {name: j for j, name in enumerate(coords)}
    rows, k = [], []
    for stiffness, _, incidence in links:
        row = np.zeros(len(coords))
        for name, coef in incidence.items():
            row[index[name]] = -coef  # compression: the wheel rises against the body
        rows.append(row)
        k.append(stiffness)
    for _, wheel, stiffness, _, _ in tires:
        row = np.zeros(len(coords))
        row[index[wheel]] = -1.0
        rows.append(row)
        k.append(stiffness)
    B, k = np.array(rows), np.array(k)
    g = p["g"]
    G = -g * np.array([p["m_s"] + p["m_r"], -p["m_r"] * p["d_f"], -p["m_r"] * p["d_k"],
                       *(p[f"m_t{i}"] for i in range(1, 6))])
    springs = k * (B @ np.linalg.solve(B.T @ (k[:, None] * B), G))
    return {name: springs[len(links) + j] for j, (name, *_) in enumerate(tires)}


def layout(vehicle: str, p: dict):
    """Coordinates, masses (a diagonal, or a whole matrix), links (k, c, stretch incidence)
    and tires (wheel, k, c, offset)."""
    if vehicle == "truck5":
        return truck5_layout(p)
    if vehicle == "quarter":
        coords = ["y_s", "y_t1"]
        masses = [p["m_s"], p["m_t1"]]
        links = [(p["k_s1"], p["c_s1"], {"y_s": 1.0, "y_t1": -1.0})]
        tires = [("1", "y_t1", p["k_t1"], p["c_t1"], 0.0)]
        return coords, masses, links, tires
    a1, a2 = p["a1"], p["a2"]
    links = [
        (p["k_s1"], p["c_s1"], {"y_s": 1.0, "theta": a1, "y_t1": -1.0}),
        (p["k_s2"], p["c_s2"], {"y_s": 1.0, "theta": -a2, "y_t2": -1.0}),
    ]
    tires = [("1", "y_t1", p["k_t1"], p["c_t1"], a1), ("2", "y_t2", p["k_t2"], p["c_t2"], -a2)]
    if vehicle == "half4":
        coords = ["y_s", "theta", "y_t1", "y_t2"]
        masses = [p["m_s"], p["J"], p["m_t1"], p["m_t2"]]
        return coords, masses, links, tires
    coords = ["y_s", "theta", "y_d", "y_p", "y_t1", "y_t2"]
    masses = [p["m_s"], p["J"], p["m_d"], p["m_p"], p["m_t1"], p["m_t2"]]
    links += [
        (p["k_d"], p["c_d"], {"y_s": 1.0, "theta": p["d1"], "y_d": -1.0}),
        (p["k_p"], p["c_p"], {"y_s": 1.0, "theta": -p["d2"], "y_p": -1.0}),
    ]
    return coords, masses, links, tires


def offsets(vehicle: str, p: dict) -> list[float]:
    return [tire[4] for tire in layout(vehicle, p)[3]]


def phi(i: int, x: float, L: float) -> float:
    return np.sqrt(2 / L) * np.sin(i * np.pi * x / L)


def dphi(i: int, x: float, L: float) -> float:
    return np.sqrt(2 / L) * (i * np.pi / L) * np.cos(i * np.pi * x / L)


def on_bridge(x: float, L: float) -> float:
    return 1.0 if 0.0 <= x <= L else 0.0


def beam(p: dict, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Modal mass, damping and stiffness of the simply supported beam (MODEL.md, Bridge):
    `N_i = mu`, `C_i = c`, `Pi_i = EI (i pi/L)^4`."""
    i = np.arange(1, n + 1)
    return (np.full(n, p["mu"]), np.full(n, p["c"]),
            p["E"] * p["I"] * (i * np.pi / p["L"]) ** 4)


def hand_model(vehicle: str, n: int, p: dict, u: float, road: dict, *, parts: bool = False):
    """M, C, K, F of `M q'' + C q' + K q = F` with the centre of mass at `u`, moving at `v`;
    with `parts`, also the convective contributions (K_conv, F_conv) alone, i.e. the terms
    multiplied by `convective`."""
    coords, masses, links, tires = layout(vehicle, p)
    nv = len(coords)
    size = nv + n
    index = {name: j for j, name in enumerate(coords)}
    L, v, kappa = p["L"], p["v"], p["convective"]
    M = np.zeros((size, size))
    C = np.zeros((size, size))
    K = np.zeros((size, size))
    F = np.zeros(size)
    K_conv = np.zeros((size, size))
    F_conv = np.zeros(size)
    M[:nv, :nv] = np.diag(masses) if np.ndim(masses) == 1 else masses
    modal = slice(nv, None)
    N, Cb, Pi = beam(p, n)
    M[modal, modal] = np.diag(N)
    C[modal, modal] = np.diag(Cb)
    K[modal, modal] = np.diag(Pi)
    for k, c, incidence in links:
        b = np.zeros(size)
        for name, coef in incidence.items():
            b[index[name]] = coef
        K += k * np.outer(b, b)
        C += c * np.outer(b, b)
    loads = static_loads(vehicle, p)
    for name, wheel, k, c, offset in tires:
        xi = u + offset
        H = on_bridge(xi, L)
        shape = np.array([phi(i, xi, L) for i in range(1, n + 1)])
        slope = np.array([dphi(i, xi, L) for i in range(1, n + 1)])
        b = np.zeros(size)  # stretch = y_t - H phi . eta - r
        b[index[wheel]] = 1.0
        b[nv:] = -H * shape
        s = np.zeros(size)  # convective part of the contact velocity / v: H phi' . eta
        s[nv:] = H * slope
        r, dr = road[f"r_{name}"], road[f"dr_{name}"]
        # Ep: k/2 (b.q - r)^2; D: c/2 (b.q' - kappa v s.q - kappa v r')^2
        K += k * np.outer(b, b)
        C += c * np.outer(b, b)
        K_conv -= c * kappa * v * np.outer(b, s)
        F += k * r * b
        F_conv += c * kappa * v * dr * b
        F[nv:] -= H * loads[name] * shape
    # the load transfer: the traction M a_fwd, h_cg below the centre of mass, pitches the
    # reported body (the first coordinate after its bounce) by M a_fwd h_cg
    if len(coords) > 1 and coords[1].startswith("theta"):
        total = sum(evaluate_mass(vehicle, p))
        F[1] += total * p.get("a_fwd", MOTION["a_fwd"]) * p["h_cg"]
    K += K_conv
    F += F_conv
    if parts:
        return M, C, K, F, K_conv, F_conv
    return M, C, K, F


# --- inputs -----------------------------------------------------------------------------------

def defaults(vehicle: str) -> dict[str, float]:
    """The model's parameters (the vehicle's, g, convective) and the test's bridge and speed."""
    own = {q.name: q.value for q in description(vehicle).parameters + run_parameters()}
    return own | BRIDGE


def random_parameters(vehicle: str, rng: np.random.Generator, convective: float) -> dict:
    """Defaults perturbed by up to +-40 % (all positive), `convective` set."""
    p = {name: value * rng.uniform(0.6, 1.4) for name, value in defaults(vehicle).items()}
    for name in ("c_t1", "c_t2"):
        if name in p:  # large enough tire damping that the convective terms weigh in
            p[name] *= rng.uniform(10.0, 100.0)
    p["convective"] = convective
    p["h_cg"], p["a_fwd"] = rng.uniform(0.5, 2.0), rng.normal(0.0, 3.0)
    return p


def evaluate_mass(vehicle: str, p: dict) -> list[float]:
    """Every body's mass (kg), from the description's data."""
    return [p[str(b.mass)] for b in load_vehicle(vehicle).bodies]


def intervals(vehicle: str, p: dict) -> list[tuple[float, float]]:
    """Ranges of the centre of mass `u` between the axles' arrivals and departures: each
    range has one on/off pattern (before, entering, both on, leaving, after)."""
    cuts = sorted({-o for o in offsets(vehicle, p)} | {p["L"] - o for o in offsets(vehicle, p)})
    edges = [cuts[0] - 10.0, *cuts, cuts[-1] + 10.0]
    return list(pairwise(edges))


def samples(vehicle: str, seed: int):
    """(p, u, road) covering every on/off pattern, convective 0 and 1, speed forward and
    backward, plus the front axle exactly on the left support (u = -a1)."""
    rng = np.random.default_rng(seed)
    out = []
    for convective in (0.0, 1.0):
        for direction in (1.0, -1.0):
            p = random_parameters(vehicle, rng, convective)
            p["v"] *= direction
            for lo, hi in intervals(vehicle, p):
                u = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
                out.append((p, u, random_road(vehicle, rng)))
        p = random_parameters(vehicle, rng, convective)
        out.append((p, -offsets(vehicle, p)[0], random_road(vehicle, rng)))
    return out


def random_road(vehicle: str, rng: np.random.Generator) -> dict[str, float]:
    road = {}
    for k in (c.name for c in description(vehicle).contacts):
        road[f"r_{k}"] = rng.normal(0.0, 0.01)
        road[f"dr_{k}"] = rng.normal(0.0, 0.01)
    return road


def vectors(model, p: dict, road: dict):
    """The model's parameters `p` and road inputs `r` in the model's order."""
    names = list(model.system.params)
    assert set(names) == set(p) - set(BRIDGE) - set(MOTION), (
        "the model's parameters differ from the description")
    return (np.array([p[name] for name in names]),
            np.array([road[name] for name in model.emitted.road]))


def contact_data(model, p: dict, u: float) -> np.ndarray:
    """`s` with the centre of mass at `u`: the test's beam's `phi_i` and `phi_i'` at each
    contact (zero off the deck), the positions, the on-flags, the touch flags (every tire
    touching) and the speed, in the order of `emit.contact_data`."""
    L, n = p["L"], model.system.modes
    values = {"u_dot": p["v"], "a_fwd": p.get("a_fwd", MOTION["a_fwd"])}
    for name, *_, offset in layout(model.system.vehicle.name, p)[3]:
        xi = u + offset
        on = on_bridge(xi, L)
        values |= {f"xi_{name}": xi, f"on_{name}": on, f"touch_{name}": 1.0}
        for i in range(1, n + 1):
            values[f"phi_{i}({name})"] = on * phi(i, xi, L)
            values[f"dphi_{i}({name})"] = on * dphi(i, xi, L)
    order = list(emit.contact_data(model.system).values())
    assert sorted(order) == sorted(values), f"contact data {order}, the test gives {values}"
    return np.array([values[name] for name in order])


def bridge_data(p: dict, n: int) -> np.ndarray:
    """`b = [N (n), C (n), Pi (n)]` of the test's beam."""
    return np.concatenate(beam(p, n))


def assert_close(got, ref, nv: int | None, what: str):
    """Relative to the norm, for the whole and for each block (vehicle / bridge rows and
    columns, split at `nv`; None: one block), so that a small block is not hidden by a large
    one."""
    ref = np.asarray(ref, dtype=float)
    got = np.asarray(got, dtype=float).reshape(ref.shape)
    whole = np.linalg.norm(ref)
    assert np.linalg.norm(got - ref) <= RTOL * whole, f"{what}: difference {got - ref}"
    halves = (slice(0, nv), slice(nv, None)) if nv is not None else (slice(None),)
    blocks = [(r,) for r in halves] if ref.ndim == 1 else [(r, c) for r in halves for c in halves]
    for block in blocks:
        diff = np.linalg.norm(got[block] - ref[block])
        assert diff <= RTOL * np.linalg.norm(ref[block]) + 1e-14 * whole, (
            f"{what}, block {block}: got {got[block]}, expected {ref[block]}")


def mats(model, p: dict, u: float, road: dict):
    pv, rv = vectors(model, p, road)
    s, b = contact_data(model, p, u), bridge_data(p, model.system.modes)
    out = model.emitted.functions["vbi_mats"](rv, pv, s, b)
    return [np.array(m, dtype=float) for m in out]


# --- tests ------------------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("n", MODES)
def test_coordinates_and_road_inputs(derived, vehicle, n):
    model = derived(vehicle, n)
    coords, _, _, tires = layout(vehicle, defaults(vehicle))
    assert [c.name for c in model.system.coords] == coords + [f"eta_{i}" for i in range(1, n + 1)]
    assert model.emitted.road == [f"{kind}_{k[0]}" for k in tires for kind in ("r", "dr")]
    # the documented layout of `s` (derive.emit): shapes contact by contact, then slopes,
    # positions, on-flags, touch flags, speed, acceleration; the runtime fills it by these names
    names = [k[0] for k in tires]
    modes = range(1, n + 1)
    expected = [f"{kind}_{i}({k})" for kind in ("phi", "dphi") for k in names for i in modes]
    expected += [f"xi_{k}" for k in names] + [f"on_{k}" for k in names]
    expected += [f"touch_{k}" for k in names] + ["u_dot", "a_fwd"]
    assert model.emitted.contact_data == list(emit.contact_data(model.system).values())
    assert model.emitted.contact_data == expected


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("n", MODES)
def test_matrices_equal_hand_model(derived, vehicle, n):
    model = derived(vehicle, n)
    nv = len(model.system.vehicle_coords)
    patterns = set()
    for p, u, road in samples(vehicle, seed=1000 * n + len(vehicle)):
        M, C, K, F = mats(model, p, u, road)
        Mh, Ch, Kh, Fh = hand_model(vehicle, n, p, u, road)
        case = f"{vehicle} n={n} u={u:.3f} v={p['v']:.3f} conv={p['convective']}"
        assert_close(M, Mh, nv, f"M {case}")
        assert_close(C, Ch, nv, f"C {case}")
        assert_close(K, Kh, nv, f"K {case}")
        assert_close(F, Fh, nv, f"F {case}")
        patterns.add(tuple(on_bridge(u + o, p["L"]) for o in offsets(vehicle, p)))
    # every on/off pattern was met: each axle entering in turn, all on, each leaving, all off
    # (random arms may reorder close axles, which only adds patterns)
    axles = len(offsets(vehicle, defaults(vehicle)))
    assert len(patterns) >= (2 if axles == 1 else 2 * axles)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("n", (1, 4))
def test_convective_terms_equal_hand_model(derived, vehicle, n):
    """The part of K and F switched by `convective`, alone and to its own norm. The beam is
    made soft (E = 1 Pa) so that the difference K(1) - K(0) does not cancel the large bending
    stiffness: the test is of the terms, not of the roundoff of EI (i pi/L)^4."""
    model = derived(vehicle, n)
    nv = len(model.system.vehicle_coords)
    checked = 0
    for p, u, road in samples(vehicle, seed=7 + n):
        if p["convective"] != 1.0:
            continue
        p = dict(p, E=1.0)
        _, _, K1, F1 = mats(model, p, u, road)
        _, _, K0, F0 = mats(model, dict(p, convective=0.0), u, road)
        *_, K_conv, F_conv = hand_model(vehicle, n, p, u, road, parts=True)
        assert_close(K1 - K0, K_conv, nv, "convective K")
        assert_close(F1 - F0, F_conv, nv, "convective F")
        checked += np.linalg.norm(K_conv) > 0
    assert checked > 0


def test_front_axle_on_left_support(derived):
    """xi_1 = 0 exactly is on the bridge (0 <= xi <= L): the shapes vanish there but not the
    slopes, so tire 1 couples with the modes through the convective term alone."""
    model = derived("half4", 4)
    p = dict(defaults("half4"))
    u = -p["a1"]
    road = {"r_1": 0.0, "dr_1": 0.0, "r_2": 0.0, "dr_2": 0.0}
    _, _, K, F = mats(model, p, u, road)
    _, _, _, Fh = hand_model("half4", 4, p, u, road)
    assert_close(F, Fh, 4, "F with xi_1 = 0")
    slopes = np.array([dphi(i, 0.0, p["L"]) for i in range(1, 5)])
    np.testing.assert_allclose(K[2, 4:], -p["c_t1"] * p["v"] * slopes, rtol=1e-12)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("n", MODES)
def test_state_derivative_equals_hand_model(derived, vehicle, n):
    """`vbi_f` gives the vehicle's `[q_v', q_v'']` and the modal loads `Q`; the hand model's
    whole `q'' = M^-1 (F - C q' - K q)` gives the first in its vehicle rows and the second as
    `Q_i = N_i eta_i'' + C_i eta_i' + Pi_i eta_i` from its mode rows, i.e. their
    `F - C q' - K q` without the bridge's own `C_i eta_i' + Pi_i eta_i`. Those are taken out
    of C and K before the product: added back after it, the roundoff of the large
    `Pi_i eta_i` would swamp a small Q (zero with every axle off the deck)."""
    model = derived(vehicle, n)
    f = model.emitted.functions["vbi_f"]
    size = len(model.system.coords)
    nv = len(model.system.vehicle_coords)
    rng = np.random.default_rng(n * 31 + len(vehicle))
    for p, u, road in samples(vehicle, seed=n + 99):
        q = rng.normal(0.0, 0.01, size)
        dq = rng.normal(0.0, 0.1, size)
        pv, rv = vectors(model, p, road)
        xv = np.concatenate([q[:nv], dq[:nv]])
        e = np.concatenate([q[nv:], dq[nv:]])
        xvdot, Q = (np.array(x, dtype=float).ravel()
                    for x in f(xv, e, rv, pv, contact_data(model, p, u)))
        M, C, K, F = hand_model(vehicle, n, p, u, road)
        acc = np.linalg.solve(M, F - C @ dq - K @ q)
        _, Cb, Pi = beam(p, n)
        modes = np.arange(nv, size)
        C[modes, modes] -= Cb
        K[modes, modes] -= Pi
        case = f"{vehicle} n={n} u={u:.3f} v={p['v']:.3f} conv={p['convective']}"
        np.testing.assert_array_equal(xvdot[:nv], dq[:nv])
        assert_close(xvdot[nv:], acc[:nv], None, f"q_v'' {case}")
        assert_close(Q, (F - C @ dq - K @ q)[nv:], None, f"Q {case}")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_op_count_linear_in_modes(derived, vehicle):
    """The per-mode increment of vbi_f's instruction count is constant: no quadratic growth."""
    ops = {n: derived(vehicle, n).emitted.functions["vbi_f"].n_instructions() for n in (4, 8, 16)}
    ratio = (ops[16] - ops[8]) / (ops[8] - ops[4])
    assert 1.6 <= ratio <= 2.4, f"instruction counts {ops}: ratio {ratio:.3f}"
