"""Symbols of the derivation: coordinates, their rates, and the functions of axle position.

Coordinates, velocities and accelerations are plain symbols (`y_s`, `dy_s`, `ddy_s`); the
time derivative along the motion is `derive.kinematics.ddt`. The axle positions `xi_k` are
symbols too, moving at the contact speed `u_dot`; the functions of position below know their
own derivatives, so the convective terms come out of differentiation, not out of hand work.

The bridge is not in the derivation: its mode shapes `phi_i(xi)` and their slopes are abstract
functions whose values at the contacts arrive at run time (zero off the deck), and its modal
mass, damping and stiffness `N_i`, `C_i`, `Pi_i` are symbols. One derived vehicle serves
every bridge, and the motion is runtime data too.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

SPEED = sp.Symbol("u_dot")  # the contacts' speed along the deck (m/s, signed), runtime data
ACCELERATION = sp.Symbol("a_fwd")  # the vehicle's acceleration, forward positive (m/s^2)


class ModeShape(sp.Function):
    """`phi_i(x)`, the bridge's mode i at `x`, arguments `(i, x)`; its value at a contact is
    runtime data (the analytic beam's `sqrt(2/L) sin(i pi x / L)`, or FE modes)."""

    nargs = 2

    def fdiff(self, argindex=2):
        return ModeSlope(*self.args)

    def _latex(self, printer):
        return rf"\varphi_{{{printer._print(self.args[0])}}}({printer._print(self.args[1])})"


class ModeSlope(sp.Function):
    """`phi_i'(x)`, the slope of the mode shape; runtime data like the shape."""

    nargs = 2

    def fdiff(self, argindex=2):
        raise NotImplementedError("the curvature of a mode shape is not needed")

    def _latex(self, printer):
        return rf"\varphi'_{{{printer._print(self.args[0])}}}({printer._print(self.args[1])})"


class Road(sp.Function):
    """`r(x)`, road roughness height (m); supplied by the runtime per axle."""

    nargs = 1

    def fdiff(self, argindex=1):
        return RoadSlope(self.args[0])

    def _latex(self, printer):
        return rf"r({printer._print(self.args[0])})"


class RoadSlope(sp.Function):
    """`r'(x)`, road slope (1); supplied by the runtime per axle."""

    nargs = 1

    def fdiff(self, argindex=1):
        raise NotImplementedError("the road curvature is not an input")

    def _latex(self, printer):
        return rf"r'({printer._print(self.args[0])})"


@dataclass(frozen=True)
class Coordinate:
    """A generalized coordinate with the symbols of its rate and acceleration."""

    name: str
    q: sp.Symbol
    dq: sp.Symbol
    ddq: sp.Symbol
    latex: str
    modal: bool = False

    @classmethod
    def make(cls, name: str, latex: str, modal: bool = False) -> Coordinate:
        return cls(name, sp.Symbol(name), sp.Symbol(f"d{name}"),
                   sp.Symbol(f"dd{name}"), latex, modal)

    def latex_names(self) -> dict[sp.Symbol, str]:
        head, under, tail = self.latex.partition("_")
        return {self.q: self.latex, self.dq: rf"\dot{{{head}}}{under}{tail}",
                self.ddq: rf"\ddot{{{head}}}{under}{tail}"}


def latex_of(name: str) -> str:
    """`y_t1` -> `y_{t1}`, `theta` -> `\\theta`, `eta_3` -> `\\eta_{3}`."""
    head, _, tail = name.partition("_")
    greek = {"theta", "eta", "xi", "mu", "phi", "varphi", "alpha", "beta", "psi"}
    head = rf"\{head}" if head in greek else head
    return f"{head}_{{{tail}}}" if tail else head


def position(k: str) -> sp.Symbol:
    """`xi_k`, the road position of contact k (m)."""
    return sp.Symbol(f"xi_{k}")


def on_bridge(k: str) -> sp.Symbol:
    """`on_k`: 1 while contact k is on the bridge, else 0; runtime data, reported only."""
    return sp.Symbol(f"on_{k}")


def touching(k: str) -> sp.Symbol:
    """`touch_k`: 1 while the tire of contact k touches the road, 0 while its wheel flies;
    runtime data, constant between the lift-off and touchdown events the engine finds."""
    return sp.Symbol(f"touch_{k}")
