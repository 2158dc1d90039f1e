"""Rainflow counting of histories too long to hold, with NumPy: turning points first, then the
four-point rule, so that counts of consecutive stretches combine exactly.

ASTM E1049-85 (2011) 5.4.4 counts with a three-point rule whose half cycles depend on where
the history starts. The four-point rule counts only closed loops: of four consecutive
reversals a, b, c, d, the pair (b, c) is a full cycle when |c - b| <= |b - a| and
|c - b| <= |d - c|; it is removed and the rule applied again. What no rule removes is the
residue. Two facts make streaming exact (McInnes and Meehan, Int. J. Fatigue 30 (2008)
547-559; Marsh et al., Int. J. Fatigue 82 (2016) 757-765):

- the full cycles of a history are those of each stretch counted alone, plus those of the
  stretches' residues concatenated in order; the residue of the whole is what is left of
  that concatenation;
- ASTM's count of a history is its four-point full cycles plus ASTM's count of its residue
  (runtime.fatigue.cycles, the maintained `rainflow` package).

Removal is done a pass at a time over every pair that qualifies (pairs that share no point:
removing one never stops another qualifying, it only widens its neighbours), which gives
the same cycles as the one-by-one stack, in any order. Values in load units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def turning_points(values: np.ndarray) -> np.ndarray:
    """The first value, every value where the history turns, the last value, as
    `rainflow.reversals` gives them: a flat stretch counts once, at its value."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return x.copy()
    keep = np.r_[True, x[1:] != x[:-1]]
    x = x[keep]                                    # plateaus to one sample
    if x.size < 3:
        return x
    d = np.diff(x)
    turn = d[:-1] * d[1:] < 0
    return x[np.r_[True, turn, True]]


def four_point(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full cycles (start values `a`, end values `b`) of alternating reversals by the
    four-point rule, and the residue left."""
    x = np.asarray(points, dtype=float)
    starts, ends = [], []
    while x.size >= 4:
        r = np.abs(np.diff(x))
        inner = r[1:-1]
        found = (inner <= r[:-2]) & (inner <= r[2:])
        found &= ~np.r_[False, found[:-1]]         # two pairs that share a point: the first
        if not found.any():
            break
        i = np.flatnonzero(found) + 1
        starts.append(x[i])
        ends.append(x[i + 1])
        keep = np.ones(x.size, dtype=bool)
        keep[i] = keep[i + 1] = False
        x = x[keep]
    if not starts:
        return np.zeros(0), np.zeros(0), x
    return np.concatenate(starts), np.concatenate(ends), x


def joined(*parts: np.ndarray) -> np.ndarray:
    """Reversals of consecutive stretches (or residues) as one history's turning points."""
    return turning_points(np.concatenate([np.asarray(p, dtype=float) for p in parts]))


@dataclass
class Stream:
    """The four-point count of a history fed in stretches: its full cycles go to `sink`
    (ranges and means, each a full cycle), its residue is kept, the last sample in it the
    history's latest (it may yet turn out not to be a reversal)."""

    residue: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def feed(self, values: np.ndarray, sink) -> None:
        """Count the next samples; `sink(ranges, means)` takes the cycles closed."""
        a, b, self.residue = four_point(joined(self.residue, values))
        if a.size:
            sink(np.abs(a - b), 0.5 * (a + b))
