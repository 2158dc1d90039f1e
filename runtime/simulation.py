"""One crossing (MODEL.md): from static equilibrium on the road with the front axle
`approach` metres before the deck's left end, until the rear axle leaves its right end, then
`after` seconds more with the vehicle on rigid road and the bridge vibrating freely.
Fixed-step RK4. The bridge is the analytic simply supported beam of the run's values
(`L`, `E`, `I`, `mu`, `c`) unless an FE bridge is given. Unless `comfort` is off, the ride
comfort channels (runtime.ride) are integrated with the run; a Case built by `case_of` has
them only when given. The tires never leave the road (the paper's bilateral contact, the
intervals where they would are reported) unless the plan's `lift_off` makes them one-sided
(runtime.liftoff: the wheels fly and land, each flight reported).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from runtime import defaults, engine, liftoff, modal, native, ride
from runtime.bridge import Bridge
from runtime.engine import Case, VehicleRun
from runtime.manifest import Output
from runtime.modal import BridgeModes
from runtime.model import Model
from runtime.params import InputError, vector
from runtime.road import SampledRoad

RK4_LIMIT = 2.78  # dt * omega on the imaginary axis that classical RK4 still damps correctly


@dataclass(frozen=True)
class Crossing:
    x0: float       # centre of mass at t = 0 (m)
    t_end: float    # s
    n_steps: int
    events: tuple[float, ...] = ()   # a wheel enters or leaves the bridge (s), ascending


@dataclass
class Result:
    """A crossing: series (if kept), peaks of every output, static loads, contact losses."""

    model: Model
    params: dict[str, float]
    dt: float
    crossing: Crossing
    engine: str
    integration: engine.Integration
    constants: dict[str, float]
    compute_seconds: float
    bridge: BridgeModes
    contact_loss: list[dict] = field(default_factory=list)
    channels: tuple[ride.Channel, ...] = ()   # ride comfort, integrated with the run
    flights: list[dict] | None = None   # lift-off: every flight of a wheel; None: bilateral

    @property
    def t(self) -> np.ndarray:
        return self.dt * np.arange(self.crossing.n_steps + 1)

    @cached_property
    def state_names(self) -> list[str]:
        """The vehicle's state, then the bridge's modal coordinates and rates, then the
        comfort channels' filter states and integrals."""
        comfort = [name for f in ride.filters(self.channels) for name in f.state_names]
        return [*self.model.state, *engine.bridge_state_names(self.bridge.n_modes), *comfort]

    @property
    def outputs(self) -> list[Output]:
        """The vehicle's outputs, then the bridge's (its deflection at mid-span)."""
        bridge = [Output(name, "m", "deflection") for name in self.bridge.outputs]
        return [*self.model.manifest.outputs, *bridge]

    def outputs_of(self, *kinds: str) -> list[Output]:
        return [o for o in self.outputs if o.kind in kinds]

    def names_of(self, *kinds: str) -> list[str]:
        return [o.name for o in self.outputs_of(*kinds)]

    @cached_property
    def output_names(self) -> list[str]:
        """Every output column: `outputs`, then each comfort channel's a_w (m/s^2)."""
        return [*(o.name for o in self.outputs), *(c.output for c in self.channels)]

    def series(self, name: str) -> np.ndarray:
        """A state or output column over time (SI)."""
        if self.integration.states is None:
            raise ValueError("this run kept no series (keep_series=False)")
        if name in self.state_names:
            return self.integration.states[:, self.state_names.index(name)]
        return self.integration.outputs[:, self.output_names.index(name)]

    def peaks(self) -> dict[str, dict[str, float]]:
        """Max, min and their times of every output in `outputs`."""
        rows = self.integration.peaks[:len(self.outputs)]   # the comfort channels' rows follow
        return {o.name: dict(zip(("max", "t_max", "min", "t_min"), map(float, row), strict=True))
                for o, row in zip(self.outputs, rows, strict=True)}

    def contact_loss_count(self) -> int:
        return sum(int(self.integration.dips[self.model.outputs.index(f"F_c{k}")])
                   for k in self.model.contacts)

    def lift_offs(self) -> dict[str, dict]:
        """Per tire of a lift-off run: its lift-offs, the first (s), the time in flight and
        the longest flight (s) (runtime.liftoff.summary)."""
        return {k: liftoff.summary([(f["t_start"], f["t_end"]) for f in self.flights or ()
                                    if f["axle"] == k])
                for k in liftoff.tires(self.model)}


def constants(model: Model, p: np.ndarray) -> dict[str, float]:
    values = np.asarray(model.function("vbi_const")(p)).ravel()
    return dict(zip(model.constants, map(float, values), strict=True))


def plan(values: dict[str, float], dt: float, approach: float, after: float,
         offsets: dict[str, float], bridge: BridgeModes) -> Crossing:
    """Start position and duration of the crossing (MODEL.md, 'Signs and reference state')."""
    if not dt > 0 or not math.isfinite(dt):
        raise InputError(f"dt must be a positive number of seconds, got {dt}")
    if approach < 0 or after < 0:
        raise InputError("approach (m) and after (s) must not be negative")
    front, rear = max(offsets.values()), min(offsets.values())
    x0 = bridge.x_left - front - approach
    distance = bridge.x_right - bridge.x_left + approach + front - rear
    t_end = distance / values["v"] + after
    n_steps = max(1, round(t_end / dt))  # the last step lands within dt/2 of the exit
    events = sorted(t for off in offsets.values() for edge in (bridge.x_left, bridge.x_right)
                    if 0.0 <= (t := (edge - x0 - off) / values["v"]) <= n_steps * dt)
    return Crossing(x0, t_end, n_steps, tuple(events))


def bridge_modes(values: dict[str, float], modes: int, bridge: Bridge | None) -> BridgeModes:
    """The run's bridge in `modes` modes: the analytic beam of the values, or an FE bridge."""
    if bridge is None:
        return modal.analytic(values["L"], values["E"], values["I"], values["mu"],
                              values["c"], modes)
    return modal.tabulated(bridge, modes)


def _contact_data(vehicle: VehicleRun, bridge: BridgeModes, t: float,
                  speed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    s, _ = engine.contact_data(vehicle, bridge, None, t)
    if speed is not None:  # standing at that speed: no acceleration either
        s[-2:] = speed, 0.0
    return s, np.zeros(2 * len(vehicle.model.contacts))


def _bridge_data(bridge: BridgeModes) -> np.ndarray:
    return np.concatenate([bridge.mass, bridge.damping, bridge.stiffness])


def system_matrices(vehicle: VehicleRun, bridge: BridgeModes, t: float,
                    road: np.ndarray | None = None, speed: float | None = None):
    """M, C, K, F of the vehicle and the bridge's modes at rest at time t."""
    s, r = _contact_data(vehicle, bridge, t, speed)
    mats = vehicle.model.function("vbi_mats")(r if road is None else road, vehicle.p, s,
                                              _bridge_data(bridge))
    return [np.asarray(m, dtype=float) for m in mats]


def static_start(vehicle: VehicleRun, bridge: BridgeModes, road: SampledRoad | None) -> np.ndarray:
    """The vehicle's state in static equilibrium on the road heights under its wheels, at rest
    (MODEL.md: no step input at t = 0); all zero on a smooth road."""
    n_v = len(vehicle.model.manifest.vehicle_coordinates)
    if road is None or not n_v:
        return np.zeros(2 * n_v)
    heights = engine.road_inputs(road, vehicle.positions(0.0))
    _, _, K, F = system_matrices(vehicle, bridge, 0.0, heights, speed=0.0)
    q = np.linalg.solve(K[:n_v, :n_v], F.ravel()[:n_v])
    return np.concatenate([q, np.zeros(n_v)])


def state_jacobian(vehicle: VehicleRun, bridge: BridgeModes, t: float) -> np.ndarray:
    """`d x' / d x` of the vehicle on the bridge at rest at time `t` (1/s)."""
    M, C, K, _ = system_matrices(vehicle, bridge, t)
    n = len(M)
    inverse = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ K, -inverse @ C]])


def highest_frequency(jacobian: np.ndarray) -> float:
    """Largest |eigenvalue| (rad/s)."""
    return float(np.abs(np.linalg.eigvals(jacobian)).max()) if jacobian.size else 0.0


def _floor_3(x: float) -> float:
    """`x` rounded down to three significant figures, so a suggested limit is inside it."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 2)
    return math.floor(x / scale * (1 + 1e-12)) * scale


def check_stability(model: Model, prepared: Plan, dt: float) -> float:
    """Refuse a dt that RK4 cannot integrate stably; return the highest frequency (rad/s)."""
    vehicle = vehicle_run(model, prepared, None)
    bridge = prepared.bridge
    middle = 0.5 * (bridge.x_left + bridge.x_right)
    t_mid = (middle - prepared.crossing.x0) / prepared.values["v"]
    jacobians = [state_jacobian(vehicle, bridge, t) for t in (0.0, t_mid)]
    omega = max(highest_frequency(j) for j in jacobians)
    if dt * omega <= RK4_LIMIT:
        return omega
    # The vehicle on its own (its rows and columns) sets a floor no mode count can lower;
    # bridge mode i rings at about i^2 omega_1.
    n_v = len(model.manifest.vehicle_coordinates)
    n = n_v + bridge.n_modes
    own = [*range(n_v), *range(n, n + n_v)]
    omega_vehicle = highest_frequency(jacobians[0][np.ix_(own, own)])
    omega_1 = float(bridge.omega[0])
    modes = int(math.sqrt(RK4_LIMIT / dt / omega_1))
    if dt * omega_vehicle > RK4_LIMIT:
        advice = "; fewer modes would not help, the vehicle itself rings that fast"
    elif modes < 1:
        advice = "; even the first bridge mode is too fast for it"
    else:
        advice = f", or at most {modes} modes at this dt" if modes < model.modes else ""
    raise InputError(
        f"dt = {dt:g} s is beyond RK4's stability limit for {model.name}: the highest "
        f"frequency is {omega:.4g} rad/s and dt * omega = {dt * omega:.3g} > {RK4_LIMIT}. "
        f"Use dt <= {_floor_3(RK4_LIMIT / omega):.3g} s{advice}.")


def check_lift_off(model: Model) -> None:
    """Lift-off needs a tire: refuse a vehicle whose contacts are all rigid."""
    if not liftoff.tires(model):
        raise InputError(f"lift-off: {model.manifest.vehicle} has no tire that can lift off "
                         f"(its contacts {', '.join(model.contacts)} are bare moving forces, "
                         "rigid); lift-off is for vehicles with wheels on tires")


def flights_of(model: Model, prepared: Plan, switches: np.ndarray, t_end: float) -> list[dict]:
    """Every flight of the crossing's wheels from the run's switches, time order per tire:
    lift-off and touchdown (s, a flight still going at the end ends at `t_end`), where (m,
    `xi_k = x0 + v t + offset_k`)."""
    out = []
    for j, k in enumerate(liftoff.tires(model)):
        offset = prepared.constants[f"offset_{k}"]
        for start, end in liftoff.flights(switches, j, t_end):
            out.append({"axle": k, "t_start": start, "t_end": end,
                        "x_start": prepared.crossing.x0 + prepared.values["v"] * start + offset,
                        "x_end": prepared.crossing.x0 + prepared.values["v"] * end + offset})
    return out


def contact_losses(result: Result) -> list[dict]:
    """Every interval with a tire force below zero (the model keeps contact; it reports)."""
    t, out = result.t, []
    for k in result.model.contacts:
        force, xi = result.series(f"F_c{k}"), result.series(f"xi_{k}")
        below = np.concatenate([[False], force < 0, [False]]).astype(int)
        starts, ends = np.flatnonzero(np.diff(below) == 1), np.flatnonzero(np.diff(below) == -1)
        for i, j in zip(starts, ends - 1, strict=True):
            out.append({"axle": k, "t_start": float(t[i]), "t_end": float(t[j]),
                        "x_start": float(xi[i]), "x_end": float(xi[j]),
                        "F_min": float(force[i:j + 1].min())})
    return out


@dataclass(frozen=True)
class Plan:
    """A crossing ready to integrate: checked values (with `x0`), timing, static loads, the
    bridge's modes, and whether the tires are one-sided (`lift_off`)."""

    values: dict[str, float]
    crossing: Crossing
    constants: dict[str, float]
    bridge: BridgeModes
    lift_off: bool = False


def prepare(model: Model, values: dict[str, float], dt: float,
            approach: float = defaults.APPROACH, after: float = defaults.AFTER,
            bridge: Bridge | None = None, lift_off: bool = False) -> Plan:
    if lift_off:
        check_lift_off(model)
    consts = constants(model, vector(model, values))
    offsets = {k: consts[f"offset_{k}"] for k in model.contacts}
    modes = bridge_modes(values, model.modes, bridge)
    crossing = plan(values, dt, approach, after, offsets, modes)
    return Plan({**values, "x0": crossing.x0}, crossing, consts, modes, lift_off)


def vehicle_run(model: Model, prepared: Plan, road: SampledRoad | None) -> VehicleRun:
    """The one vehicle of a crossing at constant speed, started at rest on its road."""
    values = prepared.values
    segments = np.array([[0.0, prepared.crossing.x0, values["v"], 0.0]])
    at_rest = VehicleRun(model, vector(model, values), segments,
                         np.zeros(len(model.state)))
    start = static_start(at_rest, prepared.bridge, road)
    return VehicleRun(model, at_rest.p, segments, start)


def case_of(model: Model, prepared: Plan, road: SampledRoad | None,
            channels: tuple[ride.Channel, ...] = ()) -> Case:
    """The crossing as the engines take it, with the comfort `channels`' filters."""
    return Case((vehicle_run(model, prepared, road),), prepared.bridge, road,
                prepared.crossing.n_steps, prepared.crossing.events, ride.filters(channels),
                lift_off=prepared.lift_off)


_warned: list[str] = []


def available_engine(name: str) -> str:
    """`name`, unless it is `c` on a machine with no C compiler: then `python`, said once."""
    if name != "c" or native.compiler() is not None:
        return name
    if not _warned:
        _warned.append(name)
        print("vbi: no C compiler found ($CC, cc or gcc): falling back to the Python engine, "
              "which is much slower", file=sys.stderr)
    return "python"


def execute(model: Model, prepared: Plan, dt: float, road: SampledRoad | None = None,
            engine_name: str = defaults.ENGINE, keep_series: bool = True,
            comfort: bool = False) -> Result:
    """Integrate a prepared crossing with the native (`c`) or the NumPy (`python`) engine;
    `comfort`: with the ride comfort channels (runtime.ride), as `run` has them by default."""
    return execute_many(model, [prepared], dt, [road], engine_name, keep_series, comfort)[0]


@dataclass(frozen=True)
class Integrated:
    """Crossings integrated together: the engine that ran them, the comfort channels they
    carry, each run's integration (or the error it diverged with, in its place) and the
    call's wall time (s)."""

    engine_name: str
    channels: tuple[ride.Channel, ...]
    outcomes: list[engine.Integration | engine.NonFiniteStateError]
    seconds: float


def _integrate_python(case: Case, dt: float,
                      keep_series: bool) -> engine.Integration | engine.NonFiniteStateError:
    try:
        return engine.integrate(case, dt, keep_series)
    except engine.NonFiniteStateError as err:
        return err


def integrate_plans(model: Model, plans: list[Plan], dt: float,
                    roads: list[SampledRoad | None], engine_name: str = defaults.ENGINE,
                    keep_series: bool = True, comfort: bool = False) -> Integrated:
    """Integrate prepared crossings, the native ones in one call; with `comfort`, the ride
    comfort channels too, if `dt` allows them (runtime.ride.too_long). A run that diverges
    does not stop the others."""
    engine_name = available_engine(engine_name)
    channels = ride.chosen_for(model, dt) if comfort else ()
    cases = [case_of(model, plan, road, channels)
             for plan, road in zip(plans, roads, strict=True)]
    start = time.perf_counter()
    if engine_name == "c":
        outcomes = native.integrate_each(cases, dt, keep_series)
    else:
        outcomes = [_integrate_python(case, dt, keep_series) for case in cases]
    return Integrated(engine_name, channels, outcomes, time.perf_counter() - start)


def shares(plans: list[Plan], seconds: float) -> list[float]:
    """Each crossing's share, by steps, of `seconds` spent on them together."""
    steps = sum(plan.crossing.n_steps for plan in plans)
    return [seconds * plan.crossing.n_steps / steps for plan in plans]


def result_of(model: Model, plan: Plan, dt: float, engine_name: str,
              integration: engine.Integration, seconds: float,
              channels: tuple[ride.Channel, ...]) -> Result:
    """The result of an integrated crossing; its contact losses if it kept its series, its
    flights if its tires were one-sided."""
    result = Result(model, plan.values, dt, plan.crossing, engine_name, integration,
                    plan.constants, seconds, plan.bridge, channels=channels)
    if integration.states is not None:
        result.contact_loss = contact_losses(result)
    if plan.lift_off:
        result.flights = flights_of(model, plan, integration.switches,
                                    plan.crossing.n_steps * dt)
    return result


def execute_many(model: Model, plans: list[Plan], dt: float, roads: list[SampledRoad | None],
                 engine_name: str = defaults.ENGINE, keep_series: bool = True,
                 comfort: bool = False) -> list[Result]:
    """integrate_plans, the first run that diverged raising; each result's
    `compute_seconds` is its share, by steps, of the whole call's time."""
    done = integrate_plans(model, plans, dt, roads, engine_name, keep_series, comfort)
    for outcome in done.outcomes:
        if isinstance(outcome, engine.NonFiniteStateError):
            raise outcome
    return [result_of(model, plan, dt, done.engine_name, integration, share, done.channels)
            for plan, integration, share in zip(plans, done.outcomes,
                                                shares(plans, done.seconds), strict=True)]


def run(model: Model, values: dict[str, float], *, dt: float = defaults.DT,
        approach: float = defaults.APPROACH, after: float = defaults.AFTER,
        road: SampledRoad | None = None, engine_name: str = defaults.ENGINE,
        keep_series: bool = True, bridge: Bridge | None = None,
        comfort: bool = True, lift_off: bool = False) -> Result:
    """Check and integrate one crossing with checked parameter `values` (SI); `comfort`:
    with the ride comfort channels (runtime.ride); `lift_off`: one-sided tires, the wheels
    fly and land (runtime.liftoff), else they never leave the road (the paper's)."""
    prepared = prepare(model, values, dt, approach, after, bridge, lift_off)
    check_stability(model, prepared, dt)
    return execute(model, prepared, dt, road, engine_name, keep_series, comfort)
