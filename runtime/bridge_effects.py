"""A run's load effects on its bridge: from a `simulation.Run` (a crossing's Result, or a
traffic run of several vehicles) to `runtime.effects`.

The time loop keeps, per step, the modal state `eta_i`, `eta_i'` (the run's state) and each
axle's contact force `F_c<k>` (N, compression positive, i.e. downward on the deck) and position
`xi_<k>` (m), every vehicle's axles together (`Run.axles`). Mode i's equation is
`N_i eta_i'' + C_i eta_i' + Pi_i eta_i = Q_i` with the vehicles' modal load
`Q_i = -sum_k F_ck phi_i(xi_k)` (the contact force presses the deck down at its axle, MODEL.md
'Loads and equations of motion'), which gives `eta_i''` at every step. The static crawl is
every axle's static load at its position at each time, summed over the axles of all vehicles:
the static response is linear, so that is the superposition of each vehicle's crawl.

The modes keep the run's normalisation: the analytic beam's `phi_i = sqrt(2/L) sin(i pi x/L)`
with `N_i = mu` (effects.SimplySupportedModes, "paper"), an FE bridge's mass-normalised modes
with `N_i = 1` (runtime.beam); `runtime.effects` divides by `N_i`, so either gives physical
effects: w (m), M (N m), V (N), a (m/s^2) at sections, with the static correction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime import effects
from runtime.beam import Modes, StaticResponse
from runtime.bridge import Bridge, Damping, Section, Support
from runtime.effects import Effects, History, Sections, Series, SimplySupportedModes
from runtime.engine import bridge_state_names
from runtime.model import Model
from runtime.params import InputError
from runtime.simulation import Result, Run, prepare
from runtime.sweep import run_cases

LOAD_BLOCK = 2_000       # load positions per FE static solve: it holds 2 x nodes x loads
KEPT = 4                 # static answers kept for reuse, each <= effects.BLOCK x 3 values
XT_STEPS = 1_500         # time rows kept for the space-time picture of M
DAF_NAMES = ("w", "M")   # the effects a sweep row reports the DAF of, at mid-span
SERIES_BUDGET = 20_000_000   # values of series a DAF sweep holds at once (160 MB)


def deck(values: dict[str, float], bridge: Bridge | None = None) -> Bridge:
    """The run's bridge as a description: the FE `bridge` given, or the analytic simply
    supported beam of the run's `L`, `E`, `I`, `mu`, `c` (m, Pa, m^4, kg/m, N s/m^2)."""
    if bridge is not None:
        return bridge
    L = values["L"]
    return Bridge(name="analytic", title="analytic simply supported beam",
                  supports=(Support(0.0), Support(L)),
                  sections=(Section(0.0, L, values["E"], values["I"], values["mu"]),),
                  damping=Damping("c", values["c"]))


def mid_span(bridge: Bridge) -> float:
    """Middle of the first span (m), where the run's `w_mid` is taken (runtime.modal)."""
    x = [s.x for s in bridge.supports]
    return 0.5 * (x[0] + x[1]) if len(x) > 1 else 0.5 * (bridge.x_start + bridge.x_end)


class _Static:
    """A bridge's exact static response (effects.StaticSource), solved LOAD_BLOCK load
    positions at a time so that an FE solve's memory stays bounded, with the last KEPT answers
    kept: the dynamic effects, their static crawl and the envelope ask for the same load
    positions in turn, and each FE solve costs a factorised solve per position."""

    def __init__(self, source):
        self.source = source
        self.kept: list[tuple[np.ndarray, np.ndarray, StaticResponse]] = []

    def static_response(self, x_load, x_at) -> StaticResponse:
        x_load = np.atleast_1d(np.asarray(x_load, dtype=float))
        x_at = np.atleast_1d(np.asarray(x_at, dtype=float))
        for loads, at, answer in self.kept:
            if (loads.shape == x_load.shape and at.shape == x_at.shape
                    and np.array_equal(loads, x_load) and np.array_equal(at, x_at)):
                return answer
        parts = [self.source.static_response(x_load[i:i + LOAD_BLOCK], x_at)
                 for i in range(0, len(x_load), LOAD_BLOCK)]
        answer = StaticResponse(*(np.concatenate([getattr(p, k) for p in parts], axis=1)
                                  for k in ("w", "M", "V")))
        self.kept = [(x_load.copy(), x_at.copy(), answer), *self.kept][:KEPT]
        return answer


def deck_of(run: Run, bridge: Bridge | None = None) -> Bridge:
    """The run's bridge as a description: the FE `bridge` given, or the analytic beam its
    modes were built of (their description holds its L, E, I, mu, c)."""
    if bridge is None and run.bridge.tabulated:
        raise InputError(f"this run is on the FE bridge {run.bridge.description.get('name')}: "
                         "give that bridge")
    return deck(run.bridge.description, bridge)


def _analytic(result: Run) -> bool:
    return not result.bridge.tabulated


def modes_of(result: Run, bridge: Bridge) -> SimplySupportedModes | Modes:
    """The modes of `result`'s run with `runtime.effects`' interface, in the run's own
    normalisation: refused if `bridge` is not the one the run used."""
    n = result.bridge.n_modes
    if _analytic(result):
        modes = SimplySupportedModes.of(bridge, n, normalisation="paper")
        same = np.allclose(modes.omega, result.bridge.omega, rtol=1e-12, atol=0)
    else:
        modes = bridge.modes(n)
        same = (result.bridge.description.get("name") == bridge.name
                and np.array_equal(modes.x, result.bridge.nodes)
                and np.array_equal(modes.w, result.bridge.w))
    if not same:
        raise InputError(f"bridge {bridge.name} is not the bridge of this run "
                         f"({result.bridge.description.get('name', 'analytic')})")
    return modes


def static_source(bridge: Bridge, n: int) -> _Static:
    """The bridge's exact static response: the closed form where it is one uniform simply
    supported span (the FE answer is exact too, but costs a solve per load position)."""
    if bridge.is_simply_supported_uniform:
        return _Static(SimplySupportedModes.of(bridge, n))
    return _Static(bridge)


def sections_of(result: Run, bridge: Bridge, at=None) -> Sections:
    """Sections at `at` (m; default effects.default_sections) with the exact static source."""
    x = effects.default_sections(bridge) if at is None else at
    modes = modes_of(result, bridge)
    return Sections(modes, x, static=static_source(bridge, modes.n))


def axle_series(result: Run) -> tuple[np.ndarray, np.ndarray]:
    """F (steps, axles; N, downward on the deck) and xi (steps, axles; m), every vehicle's
    axles in `Run.axles` order."""
    axles = result.axles()
    return (np.column_stack([result.series(a.force) for a in axles]),
            np.column_stack([result.series(a.position) for a in axles]))


def history(result: Run, modes: SimplySupportedModes | Modes) -> History:
    """What `runtime.effects` needs of a run that kept its series; `eta''` from each mode's
    equation with `Q_i = -sum_k F_ck phi_i(xi_k)`."""
    n, b = result.bridge.n_modes, result.bridge
    names = bridge_state_names(n)
    eta = np.column_stack([result.series(name) for name in names[:n]])
    rate = np.column_stack([result.series(name) for name in names[n:]])
    F, xi = axle_series(result)
    phi = modes.shape(xi.ravel()).reshape(*xi.shape, n)
    Q = -np.einsum("sk,ski->si", F, phi)
    eta_dd = (Q - b.damping * rate - b.stiffness * eta) / b.mass
    return History(result.t, eta, eta_dd, F, xi)


def static_loads(result: Run) -> np.ndarray:
    """Each axle's static load f_c<k> (N, downward), in `Run.axles` order."""
    return np.array([a.static for a in result.axles()])


def is_train(result: Run) -> bool:
    """Vehicles without degrees of freedom: every contact is a bare moving force."""
    return not any(m.manifest.vehicle_coordinates for m in result.models)


def _rows(steps: int, columns: int):
    """Blocks of steps as effects.envelope takes them, so that both ask the same positions."""
    size = max(1, effects.BLOCK // max(1, columns))
    for start in range(0, steps, size):
        yield slice(start, min(start + size, steps))


def _part(h: History, rows) -> History:
    return History(h.t[rows], h.eta[rows], h.eta_dd[rows], h.F[rows], h.xi[rows])


@dataclass(frozen=True)
class Profile:
    """Along the envelope grid `x` (m): max and min over time of each effect, dynamic
    (corrected) and static (the crawl), {"w": (max, min), ...} of arrays (len(x),); and M over
    (x, t) on at most XT_STEPS evenly spaced steps `t` (s), `M_xt` (len(t), len(x), N m)."""

    x: np.ndarray
    dynamic: dict[str, tuple[np.ndarray, np.ndarray]]
    static: dict[str, tuple[np.ndarray, np.ndarray]]
    t: np.ndarray
    M_xt: np.ndarray


def grid_pass(grid: Sections, h: History, f: np.ndarray) -> tuple[Profile, dict]:
    """The grid's profiles, space-time M and envelope (effects.envelope), a block of steps at
    a time: each block's static answers serve all three."""
    keep = np.unique(np.linspace(0, len(h.t) - 1, min(XT_STEPS, len(h.t))).round().astype(int))
    found: dict[tuple[str, str], list] = {}
    rows_xt, envelope = [], None
    for rows in _rows(len(h.t), h.F.shape[1] * len(grid.x)):
        part = _part(h, rows)
        envelope = _merged(envelope, effects.envelope(grid, part))
        dyn = effects.section_effects(grid, part).corrected
        sta = effects.static_effects(grid, f, part.xi)
        for key, series in (("dynamic", dyn), ("static", sta)):
            for name in effects.NAMES:
                y = getattr(series, name)
                found.setdefault((key, name), []).append((y.max(axis=0), y.min(axis=0)))
        rows_xt.append(dyn.M[np.isin(np.arange(rows.start, rows.stop), keep)])
    reduced = {k: (np.max([p[0] for p in v], axis=0), np.min([p[1] for p in v], axis=0))
               for k, v in found.items()}
    made = Profile(grid.x, {n: reduced[("dynamic", n)] for n in effects.NAMES},
                   {n: reduced[("static", n)] for n in ("w", "M", "V")}, h.t[keep],
                   np.concatenate(rows_xt))
    return made, envelope


PARTNER = {"M": "V", "V": "M"}   # the coincident value effects.envelope gives at each extreme


def _merged(earlier: dict | None, later: dict) -> dict:
    """The envelope over two runs of steps, from effects.envelope of each; a tie keeps the
    earlier, as effects.envelope does."""
    if earlier is None:
        return later
    out = {k: dict(earlier[k]) for k in effects.NAMES}
    out["coincident"] = dict(earlier["coincident"])
    for k in effects.NAMES:
        for kind, wins in (("max", np.greater), ("min", np.less)):
            if wins(later[k][kind], earlier[k][kind]):
                out[k].update({f: later[k][f] for f in (kind, f"x_{kind}", f"t_{kind}")})
                if k in PARTNER:
                    name = f"{PARTNER[k]}_at_{k}_{kind}"
                    out["coincident"][name] = later["coincident"][name]
    return out


@dataclass(frozen=True)
class Analysis:
    """A run's load effects: at the sections (`effects`, `static`), the envelopes, the
    grid profiles, the modes needed and, for a train, the deck-acceleration check."""

    sections: Sections
    effects: Effects
    static: Series
    envelopes: dict
    profile: Profile
    modes_needed: dict
    acceleration: dict | None
    bridge: Bridge


def deck_acceleration(grid: Sections, h: History, track: str) -> dict:
    """effects.deck_acceleration over the grid, or why it was not checked."""
    try:
        return {"checked": True, **effects.deck_acceleration(grid, h, track)}
    except InputError as err:
        return {"checked": False, "track": track, "reason": str(err)}


def analyse(result: Run, bridge: Bridge | None = None, at=None,
            track: str = "ballasted") -> Analysis:
    """Every load effect of a run that kept its series, one vehicle or several. `bridge`:
    the FE bridge of the run (None: the analytic beam); `at`: sections (m); `track`: of the
    EN 1990 check."""
    described = deck_of(result, bridge)
    sections = sections_of(result, described, at)
    h = history(result, sections.modes)
    grid = Sections(sections.modes, effects.default_grid(sections.modes), sections.static)
    f = static_loads(result)
    made, envelope = grid_pass(grid, h, f)
    return Analysis(sections, effects.section_effects(sections, h),
                    effects.static_effects(sections, f, h.xi), envelope, made,
                    effects.modes_needed(sections, h),
                    deck_acceleration(grid, h, track) if is_train(result) else None, described)


def labels(analysis: Analysis) -> list[str]:
    """The sections' keys as the summary writes them ("12.5"), section order."""
    return list(effects.section_extremes(analysis.effects))


def columns(analysis: Analysis) -> dict[str, np.ndarray]:
    """`w@<x>`, `M@<x>`, `V@<x>`, `a@<x>` per section (corrected), each over time."""
    series = analysis.effects.corrected
    return {f"{name}@{key}": getattr(series, name)[:, j]
            for j, key in enumerate(labels(analysis)) for name in effects.NAMES}


def summary(analysis: Analysis) -> dict:
    """The summary's load-effect entries (SI): sections, envelopes, static, daf,
    modes_needed and, for a train, deck_acceleration."""
    static = Effects(analysis.effects.t, analysis.effects.x, analysis.static, analysis.static)
    static_sections = {key: {k: v for k, v in entry.items() if k != "a"}
                       for key, entry in effects.section_extremes(static).items()}
    out = {"sections": effects.section_extremes(analysis.effects),
           "envelopes": analysis.envelopes,
           "static": static_sections,
           "daf": effects.daf(analysis.effects.corrected, analysis.static, analysis.sections.x),
           "modes_needed": analysis.modes_needed,
           "load_effects": {"bridge": analysis.bridge.name,
                            "sections": [float(x) for x in analysis.sections.x],
                            "grid_points": len(analysis.profile.x),
                            "static_correction": True,
                            "static": "the static axle loads at the same positions (crawl)"}}
    if analysis.acceleration is not None:
        out["deck_acceleration"] = analysis.acceleration
    return out


def daf_at_mid_span(result: Run, bridge: Bridge | None = None) -> dict[str, float | None]:
    """`DAF_w_mid`, `DAF_M_mid`: DAF of w and M at the middle of the first span (None where
    the static effect vanishes), from a run that kept its series."""
    described = deck_of(result, bridge)
    sections = sections_of(result, described, [mid_span(described)])
    h = history(result, sections.modes)
    dynamic = effects.section_effects(sections, h).corrected
    static = effects.static_effects(sections, static_loads(result), h.xi)
    ratios = next(iter(effects.daf(dynamic, static, sections.x).values()))
    return {f"DAF_{name}_mid": ratios[name]["DAF"] for name in DAF_NAMES}


def first_frequency_hz(result: Run) -> float:
    """The run's bridge's fundamental frequency f_1 (Hz)."""
    return float(result.bridge.omega[0]) / (2 * math.pi)


def resonance(result: Run, coach: float, orders: int = 4) -> dict:
    """EN 1991-2 Eq. (6.9) resonance speeds of a train with coach length `coach` (m) on the
    run's bridge: {"f1_hz", "D", "speeds"} (Hz, m, m/s)."""
    f1 = first_frequency_hz(result)
    return {"f1_hz": f1, "D": coach,
            "speeds": [float(v) for v in effects.resonance_speeds(f1, coach, orders)]}


def check_sections(values: dict[str, float], bridge: Bridge | None, at) -> None:
    """Refuse sections `at` (m) that are not finite or lie off the deck, before a run."""
    if at is None:
        return
    described = deck(values, bridge)
    x = np.atleast_1d(np.asarray(at, dtype=float))
    if not len(x) or not np.all(np.isfinite(x)):
        raise InputError(f"sections must be a non-empty list of finite positions (m), got "
                         f"{x.tolist()}")
    if np.any(x < described.x_start) or np.any(x > described.x_end):
        raise InputError(f"sections {x.tolist()} must lie on the deck of {described.name}, "
                         f"[{described.x_start:g}, {described.x_end:g}] m")


def _series_size(model: Model, plan) -> int:
    """Values a run's kept series hold: its steps x (state + outputs)."""
    width = len(model.state) + 2 * plan.bridge.n_modes + len(model.outputs) + 1
    return (plan.crossing.n_steps + 1) * width


def _groups(model: Model, cases: list[dict], options: dict,
            bridge: Bridge | None) -> list[list[int]]:
    """Consecutive cases whose series together stay within SERIES_BUDGET values (at least one
    case a group)."""
    groups: list[list[int]] = [[]]
    held = 0
    for i, case in enumerate(cases):
        plan = prepare(model, case, options["dt"], options["approach"], options["after"], bridge)
        size = _series_size(model, plan)
        if groups[-1] and held + size > SERIES_BUDGET:
            groups.append([])
            held = 0
        groups[-1].append(i)
        held += size
    return groups


def daf_sweep(model: Model, cases: list[dict], *, keep_series: bool, bridge: Bridge | None = None,
              progress=None, **options) -> tuple[list[Result], float, list[dict]]:
    """`sweep.run_cases` with every run's DAF at mid-span (daf_at_mid_span). Unless
    `keep_series`, the series are kept for a group of runs at a time and dropped once their
    DAF is known, so memory stays bounded; returns the results, the integrations' wall time
    (s) and each run's DAF columns."""
    groups = ([list(range(len(cases)))] if keep_series
              else _groups(model, cases, options, bridge))
    results, dafs, seconds = [], [], 0.0
    for group in groups:
        done, spent = run_cases(model, [cases[i] for i in group], keep_series=True,
                                bridge=bridge, progress=progress, **options)
        seconds += spent
        for result in done:
            dafs.append(daf_at_mid_span(result, bridge))
            if not keep_series:
                result.integration.states = result.integration.outputs = None
        results += done
    return results, seconds, dafs
