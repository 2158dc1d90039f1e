"""SciPy baseline: the same equations as bench/baseline.c (MODEL.md) as a NumPy right-hand
side, integrated by scipy.integrate.solve_ivp (RK45, default tolerances) over one crossing.

Only the integration is timed. The reported forces are computed afterwards on the RK4 time
grid from the solver's dense output, so that its peaks are sampled as finely as the RK4 ones
and their difference measures accuracy, not sampling.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


@dataclass
class ScipyRun:
    v: float
    t_end: float
    seconds: float
    nfev: int
    n_steps: int          # accepted RK45 steps
    peaks: dict[str, tuple[float, float]]   # name -> (max, min) on the RK4 grid


class HalfCarBeam:
    """M q'' + C q' + K q = F of the 6-DOF half car on an n-mode simply supported beam,
    assembled directly as forces; q = (y_s, theta, y_d, y_p, y_t1, y_t2, eta_1..eta_n)."""

    def __init__(self, values: dict[str, float], modes: int, v: float):
        self.p, self.n, self.v = dict(values), modes, v
        p = self.p
        b = p["a1"] + p["a2"]
        g = p["g"]
        self.fc1 = (p["m_t1"] + p["m_s"] * p["a2"] / b + p["m_d"] * (p["a2"] + p["d1"]) / b
                    + p["m_p"] * (p["a2"] - p["d2"]) / b) * g
        self.fc2 = (p["m_t2"] + p["m_s"] * p["a1"] / b + p["m_d"] * (p["a1"] - p["d1"]) / b
                    + p["m_p"] * (p["a1"] + p["d2"]) / b) * g
        self.k = np.arange(1, modes + 1) * np.pi / p["L"]
        self.amp = np.sqrt(2.0 / p["L"])
        self.Pi = p["E"] * p["I"] * self.k ** 4
        self.phi_mid = self.amp * np.sin(self.k * p["L"] / 2)
        self.x0 = -p["a1"]
        self.t_end = (p["L"] + p["a1"] + p["a2"]) / v

    def _contact(self, xi: float, eta: np.ndarray, deta: np.ndarray):
        """H, phi_i(xi), contact height and (total) contact velocity."""
        if not 0.0 <= xi <= self.p["L"]:
            return 0.0, None, 0.0, 0.0
        phi = self.amp * np.sin(self.k * xi)
        dphi = self.amp * self.k * np.cos(self.k * xi)
        w = phi @ eta
        wd = phi @ deta + self.p["convective"] * self.v * (dphi @ eta)
        return 1.0, phi, w, wd

    def forces(self, t: float, x: np.ndarray):
        p, n = self.p, self.n
        N = 6 + n
        ys, th, yd, yp, yt1, yt2 = x[:6]
        dys, dth, dyd, dyp, dyt1, dyt2 = x[N:N + 6]
        eta, deta = x[6:N], x[N + 6:]
        xi1 = (p["a1"] + self.x0) + t * self.v
        xi2 = (self.x0 - p["a2"]) + t * self.v
        H1, phi1, w1, wd1 = self._contact(xi1, eta, deta)
        H2, phi2, w2, wd2 = self._contact(xi2, eta, deta)
        S1 = p["k_s1"] * (ys + p["a1"] * th - yt1) + p["c_s1"] * (dys + p["a1"] * dth - dyt1)
        S2 = p["k_s2"] * (ys - p["a2"] * th - yt2) + p["c_s2"] * (dys - p["a2"] * dth - dyt2)
        Sd = p["k_d"] * (ys + p["d1"] * th - yd) + p["c_d"] * (dys + p["d1"] * dth - dyd)
        Sp = p["k_p"] * (ys - p["d2"] * th - yp) + p["c_p"] * (dys - p["d2"] * dth - dyp)
        T1 = p["k_t1"] * (yt1 - w1) + p["c_t1"] * (dyt1 - wd1)
        T2 = p["k_t2"] * (yt2 - w2) + p["c_t2"] * (dyt2 - wd2)
        return (S1, S2, Sd, Sp, T1, T2), (H1, phi1), (H2, phi2), eta, deta

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        p, N = self.p, 6 + self.n
        (S1, S2, Sd, Sp, T1, T2), (H1, phi1), (H2, phi2), eta, deta = self.forces(t, x)
        a = np.empty(N)
        a[0] = -(S1 + S2 + Sd + Sp) / p["m_s"]
        a[1] = -(p["a1"] * S1 - p["a2"] * S2 + p["d1"] * Sd - p["d2"] * Sp) / p["J"]
        a[2] = Sd / p["m_d"]
        a[3] = Sp / p["m_p"]
        a[4] = (S1 - T1) / p["m_t1"]
        a[5] = (S2 - T2) / p["m_t2"]
        load = np.zeros(self.n)
        if H1:
            load += phi1 * (T1 - self.fc1)
        if H2:
            load += phi2 * (T2 - self.fc2)
        a[6:] = (load - self.Pi * eta - p["c"] * deta) / p["mu"]
        return np.concatenate([x[N:], a])

    def outputs(self, t: float, x: np.ndarray) -> dict[str, float]:
        p = self.p
        (S1, S2, Sd, Sp, T1, T2), _, _, eta, _ = self.forces(t, x)
        return {"F_c1": self.fc1 - T1, "F_c2": self.fc2 - T2,
                "F_s1": self.fc1 - p["m_t1"] * p["g"] - S1,
                "F_s2": self.fc2 - p["m_t2"] * p["g"] - S2,
                "F_d": p["m_d"] * p["g"] + Sd, "F_p": p["m_p"] * p["g"] + Sp,
                "w_mid": float(self.phi_mid @ eta)}


def crossing(values: dict[str, float], modes: int, v: float, dt: float,
             tolerances: dict[str, float] | None = None) -> ScipyRun:
    """One crossing from rest with solve_ivp(RK45): default rtol/atol unless `tolerances`
    gives them; peaks sampled every `dt` (s), as the RK4 run's."""
    system = HalfCarBeam(values, modes, v)
    x0 = np.zeros(2 * (6 + modes))
    # the RK4 run's steps: round(t_end / dt) of them, so it may end up to dt/2 past t_end
    grid = dt * np.arange(round(system.t_end / dt) + 1)
    start = time.perf_counter()
    sol = solve_ivp(system.rhs, (0.0, grid[-1]), x0, method="RK45", dense_output=True,
                    **(tolerances or {}))
    seconds = time.perf_counter() - start
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    rows = [system.outputs(t, x) for t, x in zip(grid, sol.sol(grid).T, strict=True)]
    peaks = {name: (max(r[name] for r in rows), min(r[name] for r in rows)) for name in rows[0]}
    return ScipyRun(v, system.t_end, seconds, int(sol.nfev), len(sol.t) - 1, peaks)
