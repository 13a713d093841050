"""Walking phases of Fig. 3: contact states, timing, weight ratios and step counts.

The sequence for footsteps 0 .. n-1 (0 and 1 the initial stance, footstep 0's foot moving
first) is

    D(initial_dsp, 0.5/0.5)  D(dsp, 0.5/0.5 -> support of footstep 1 = 1)
    SSP(ssp)  D(dsp)  SSP(ssp)  D(dsp) ... SSP(ssp)
    D(dsp, last support 1 -> 0.5/0.5)  D(final_dsp, 0.5/0.5)

with one SSP per footstep 2 .. n-1. In an intermediate D the weight moves linearly (eq. (4))
from the old support foot to the foot that has just landed. The two transfer D phases next
to the initial and final D are our choice (the paper's Fig. 3 only shows that the first and
last D have 0.5/0.5): they keep the weights continuous in time.

Step counts ``s_i,k`` (Section 3.2) start at 0 and grow by one at each touchdown of foot i, so
a swinging foot keeps the count (and ``foothold_*``) of the footstep it has just left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from planner.errors import PlannerError
from planner.footsteps import Footstep, validate_footsteps

PhaseKind = Literal["D", "R", "L"]


@dataclass(frozen=True)
class Phase:
    """One phase k, the interval ``[t_start, t_start + duration]``.

    Attributes:
        kind: ``"D"`` double support, ``"R"`` right support, ``"L"`` left support.
        t_start: start time t_k (s).
        duration: tau_k (s).
        foothold_r, foothold_l: global footstep index each foot stands on, or has just left if
            it swings in this phase.
        swing_to: global footstep index the swing foot lands on at ``t_end`` (None in D).
        step_r, step_l: step counts s_r,k, s_l,k.
        w_r_start, w_r_end: right weight ratio at t_k and t_k+1 (eq. (4)); w_l = 1 - w_r.
    """

    kind: PhaseKind
    t_start: float
    duration: float
    foothold_r: int
    foothold_l: int
    swing_to: int | None
    step_r: int
    step_l: int
    w_r_start: float
    w_r_end: float

    @property
    def t_end(self) -> float:
        """t_k + tau_k (s)."""
        return self.t_start + self.duration

    @property
    def w_l_start(self) -> float:
        return 1.0 - self.w_r_start

    @property
    def w_l_end(self) -> float:
        return 1.0 - self.w_r_end

    @property
    def swing_foot(self) -> str | None:
        """``"left"`` in R, ``"right"`` in L, None in D."""
        return {"R": "left", "L": "right"}.get(self.kind)

    @property
    def contact_r(self) -> bool:
        return self.kind != "L"

    @property
    def contact_l(self) -> bool:
        return self.kind != "R"

    def foothold(self, foot: str) -> int:
        """Global footstep index of ``foot`` (see ``foothold_r``)."""
        return self.foothold_r if foot == "right" else self.foothold_l

    def weights(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Weight ratios ``(w_r, w_l)`` at absolute times t (any shape), eq. (4).

        Times outside the phase are clipped to it (the weights stay in [0, 1]).
        """
        s = np.clip((np.asarray(t, dtype=float) - self.t_start) / self.duration, 0.0, 1.0)
        w_r = (1.0 - s) * self.w_r_start + s * self.w_r_end
        return w_r, 1.0 - w_r


def _check_duration(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v > 0.0):
        raise PlannerError(f"{name}: {value!r}; must be a finite duration > 0 s")
    return v


def make_phases(
    footsteps: Sequence[Footstep],
    ssp: float,
    dsp: float,
    initial_dsp: float,
    final_dsp: float,
) -> tuple[Phase, ...]:
    """The phase sequence of Fig. 3 for an alternating footstep sequence.

    Args:
        footsteps: n >= 3 alternating footsteps (0, 1: initial stance).
        ssp, dsp, initial_dsp, final_dsp: durations (s), all > 0.

    Returns:
        ``2 (n - 2) + 3`` phases: initial D, transfer D, n-2 SSPs with n-3 D between them,
        transfer D, final D.
    """
    steps = validate_footsteps(footsteps)
    ssp = _check_duration("ssp", ssp)
    dsp = _check_duration("dsp", dsp)
    initial_dsp = _check_duration("initial_dsp", initial_dsp)
    final_dsp = _check_duration("final_dsp", final_dsp)

    on = {steps[0].foot: 0, steps[1].foot: 1}
    count = {"right": 0, "left": 0}
    phases: list[Phase] = []
    t = 0.0

    def add(
        kind: PhaseKind, duration: float, w_r0: float, w_r1: float, swing_to: int | None
    ) -> None:
        nonlocal t
        phases.append(
            Phase(
                kind,
                t,
                duration,
                on["right"],
                on["left"],
                swing_to,
                count["right"],
                count["left"],
                w_r0,
                w_r1,
            )  # fmt: skip
        )
        t += duration

    def w_r_of(support: str) -> float:
        return 1.0 if support == "right" else 0.0

    add("D", initial_dsp, 0.5, 0.5, None)
    support = steps[1].foot
    add("D", dsp, 0.5, w_r_of(support), None)
    n = len(steps)
    for j in range(2, n):
        swing = steps[j].foot
        add("R" if support == "right" else "L", ssp, w_r_of(support), w_r_of(support), j)
        on[swing] = j
        count[swing] += 1
        if j < n - 1:
            add("D", dsp, w_r_of(support), w_r_of(swing), None)
            support = swing
        else:
            add("D", dsp, w_r_of(support), 0.5, None)
    add("D", final_dsp, 0.5, 0.5, None)
    return tuple(phases)


def total_duration(phases: Sequence[Phase]) -> float:
    """t_f, the end of the last phase (s)."""
    return phases[-1].t_end


def phase_index(phases: Sequence[Phase], t: ArrayLike) -> np.ndarray:
    """Index k of the phase containing each time t (any shape).

    Right-continuous: t = t_k belongs to phase k; times outside [0, t_f] are clipped to the
    first or last phase.
    """
    starts = np.array([p.t_start for p in phases])
    k = np.searchsorted(starts, np.asarray(t, dtype=float), side="right") - 1
    return np.clip(k, 0, len(phases) - 1)
