"""What an engine returns, and the NumPy reference engine: the same RK4 as `rk4.c`, over
the serialized CasADi functions, as the cross-check of the native one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.model import Model
from runtime.road import SampledRoad


class NonFiniteStateError(ArithmeticError):
    """The state stopped being finite: the run diverged."""

    def __init__(self, t: float, coordinate: str):
        super().__init__(f"the state became non-finite at t = {t:.6g} s in {coordinate}")
        self.t, self.coordinate = t, coordinate


@dataclass
class Integration:
    states: np.ndarray | None    # (steps + 1) x state
    outputs: np.ndarray | None   # (steps + 1) x outputs
    peaks: np.ndarray            # outputs x (max, t_max, min, t_min)
    dips: np.ndarray             # times each output went below zero


def road_inputs(model: Model, road: SampledRoad | None, xi: np.ndarray) -> np.ndarray:
    """`[r_1, dr_1, r_2, dr_2, ...]` at the contact positions `xi` (m)."""
    if road is None:
        return np.zeros(2 * len(xi))
    height, slope = road.at(xi)
    return np.column_stack([height, slope]).ravel()


def rk4(rate, t: float, h: float, x: np.ndarray, k1: np.ndarray) -> np.ndarray:
    """One classical RK4 step of length `h` from `(t, x)`, with `k1 = rate(t, x)`."""
    k2 = rate(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = rate(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = rate(t + h, x + h * k3)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def advance(rate, t: float, end: float, dt: float, x: np.ndarray, k1: np.ndarray,
            events: tuple[float, ...]) -> np.ndarray:
    """From `t` to `end`, split around every event inside as `rk4.c` does: a bridging
    substep of 1e-6 dt across each jump of the state derivative."""
    gap, at = 1e-6 * dt, t
    cuts = []
    for e in events:
        lo, hi = max(at, e - gap), min(end, e + gap)
        if hi <= at or lo >= end:
            continue
        if lo > at:
            cuts.append((at, lo - at))
        cuts.append((lo, hi - lo))
        at = hi
    if at < end:
        cuts.append((at, end - at))
    for start, h in cuts:
        x = rk4(rate, start, h, x, k1 if start == t else rate(start, x))
    return x


def integrate(model: Model, p: np.ndarray, dt: float, n_steps: int,
              road: SampledRoad | None, keep_series: bool,
              events: tuple[float, ...] = ()) -> Integration:
    """RK4 from rest in Python; slow, but independent of the C loop."""
    f, out = model.function("vbi_f"), model.function("vbi_out")
    names = model.parameter_names
    v, x0 = p[names.index("v")], p[names.index("x0")]
    constants = np.asarray(model.function("vbi_const")(p)).ravel()
    offsets = constants[-len(model.contacts):]

    def rate(t: float, x: np.ndarray) -> np.ndarray:
        r = road_inputs(model, road, x0 + v * t + offsets)
        return np.asarray(f(t, x, r, p)).ravel()

    def report(t: float, x: np.ndarray) -> np.ndarray:
        r = road_inputs(model, road, x0 + v * t + offsets)
        return np.asarray(out(t, x, r, p)).ravel()

    x = np.zeros(len(model.state))
    states = np.empty((n_steps + 1, len(x)))
    outputs = np.empty((n_steps + 1, len(model.outputs)))
    states[0], outputs[0] = x, report(0.0, x)
    for step in range(1, n_steps + 1):
        t = (step - 1) * dt
        x = advance(rate, t, step * dt, dt, x, rate(t, x), events)
        bad = ~np.isfinite(x)
        if bad.any():
            raise NonFiniteStateError(step * dt, model.state[int(np.argmax(bad))])
        states[step], outputs[step] = x, report(step * dt, x)
    times = dt * np.arange(n_steps + 1)
    i_max, i_min = outputs.argmax(axis=0), outputs.argmin(axis=0)
    columns = np.arange(outputs.shape[1])
    peaks = np.column_stack([outputs[i_max, columns], times[i_max],
                             outputs[i_min, columns], times[i_min]])
    below = outputs < 0
    dips = below[0].astype(int) + (below[1:] & ~below[:-1]).sum(axis=0)
    if not keep_series:
        states = outputs = None
    return Integration(states, outputs, peaks, dips)
