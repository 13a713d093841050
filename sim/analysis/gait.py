"""Gait type of each step from contacts and foot pitch: the paper's Fig. 1 and Fig. 9.

Half a walking cycle of foot A (the trailing foot) and foot B (the leading one): A's heel lifts
(heel-off: A starts to roll onto its toe), B lands, A lifts off. The paper's types are told
apart by when A's heel lifts:

- ``flat``: A never rolls onto its toe; it lifts off flat;
- ``heel-off in SSP``: A's heel lifts while B is still in the air (single support), then B
  lands; more reach, less margin;
- ``heel-off in DSP``: B lands first, then A's heel lifts (during double support);
- ``early heel-off``: A's heel lifts before B has lifted off behind it (neither of the
  paper's types; reported so that nothing is forced into a class).

:func:`classify_steps` works on any contact and pitch traces: MuJoCo's measured contacts and
sole pitch (the simulated robot) or the plan's reference contacts and pitch (the plan's own
gait table), from a log (:func:`sim.analysis.traces.gait_traces`) or made by hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FLAT = "flat"
HEEL_OFF_SSP = "heel-off in SSP"
HEEL_OFF_DSP = "heel-off in DSP"
EARLY = "early heel-off"
#: The step types, in the order of Fig. 1 (flat, DSP, SSP), then the one outside it.
KINDS = (FLAT, HEEL_OFF_DSP, HEEL_OFF_SSP, EARLY)
#: Foot pitch (rad) beyond which the heel counts as lifted (toe) or the toe (heel strike).
PITCH_THRESHOLD_RAD = math.radians(1.0)
#: Contact changes shorter than this (s) are bounces, not touch-downs or lift-offs.
DEBOUNCE_S = 0.02
FEET = ("right", "left")


@dataclass(frozen=True)
class Step:
    """One step: foot ``foot`` lifts off at ``liftoff_t`` and lands again at ``touchdown_t``.

    Attributes:
        foot: ``"right"`` or ``"left"``, the foot that steps.
        liftoff_t: its lift-off (s).
        heel_off_t: when its heel lifted before that lift-off (s), None for a flat lift-off.
        touchdown_t: its next touch-down (s), None if it never lands again in the trace.
        kind: one of :data:`KINDS`.
        heel_strike: whether it lands on its heel (pitch below -threshold at touch-down).
        toe_off_pitch_rad: its pitch at lift-off (rad).
        length_m: the step's length, forward distance from the other foot to where this one
            lands (m), when foot positions were given; else None.
    """

    foot: str
    liftoff_t: float
    heel_off_t: float | None
    touchdown_t: float | None
    kind: str
    heel_strike: bool
    toe_off_pitch_rad: float
    length_m: float | None = None


def contact_intervals(
    t: np.ndarray, contact: np.ndarray, debounce_s: float = DEBOUNCE_S
) -> list[tuple[int, int]]:
    """Contact periods [(start index, end index exclusive)] of one foot's boolean trace
    (n,), after filling gaps shorter than ``debounce_s`` and dropping contacts shorter than
    it."""
    c = np.asarray(contact, bool).copy()
    t = np.asarray(t, float)

    def runs(x: np.ndarray, value: bool) -> list[tuple[int, int]]:
        out, k, n = [], 0, x.size
        while k < n:
            if x[k] == value:
                j = k
                while j < n and x[j] == value:
                    j += 1
                out.append((k, j))
                k = j
            else:
                k += 1
        return out

    def length(a: int, b: int) -> float:
        return float(t[b - 1] - t[a]) + (float(t[1] - t[0]) if t.size > 1 else 0.0)

    for a, b in runs(c, False):  # short gaps inside contact: a bounce
        if a > 0 and b < c.size and length(a, b) < debounce_s:
            c[a:b] = True
    return [(a, b) for a, b in runs(c, True) if length(a, b) >= debounce_s]


def classify_steps(
    t: np.ndarray,
    contact: np.ndarray,
    pitch: np.ndarray,
    foot_x: np.ndarray | None = None,
    threshold_rad: float = PITCH_THRESHOLD_RAD,
    debounce_s: float = DEBOUNCE_S,
) -> list[Step]:
    """Every step in the traces, in order of lift-off.

    Args:
        t: (n,) times (s).
        contact: (n, 2) bool, right and left foot in contact.
        pitch: (n, 2) foot pitch (rad), + when rolled onto the toe.
        foot_x: (n, 2) forward position of each foot (m), for the step lengths (optional).
        threshold_rad: pitch beyond which the heel (toe) is lifted.
        debounce_s: contact changes shorter than this are ignored.
    """
    t = np.asarray(t, float)
    contact = np.asarray(contact, bool)
    pitch = np.asarray(pitch, float)
    spans = [contact_intervals(t, contact[:, i], debounce_s) for i in range(2)]
    on = np.zeros_like(contact)
    for i in range(2):
        for a, b in spans[i]:
            on[a:b, i] = True
    steps = []
    for i in range(2):
        other = 1 - i
        other_td = [a for a, _ in spans[other]]
        for j, (a, b) in enumerate(spans[i]):
            if b >= t.size:  # still standing at the end: no lift-off
                continue
            lo = b  # first tick in the air
            toe = pitch[lo - 1, i]
            # heel-off: the start of the last stretch of stance rolled onto the toe
            ho = None
            if toe > threshold_rad:
                k = lo - 1
                while k > a and pitch[k - 1, i] > threshold_rad:
                    k -= 1
                ho = k
            if ho is None:
                kind = FLAT
            elif not on[ho, other]:
                kind = HEEL_OFF_SSP
            elif any(a < td <= ho for td in other_td):  # the other foot landed in this stance
                kind = HEEL_OFF_DSP
            else:  # the other foot has not stepped yet: it still stands behind (or beside)
                kind = EARLY
            td = spans[i][j + 1][0] if j + 1 < len(spans[i]) else None
            strike = td is not None and bool(pitch[td, i] < -threshold_rad)
            length = None
            if foot_x is not None and td is not None:
                length = float(foot_x[td, i] - foot_x[td, other])
            steps.append(
                Step(
                    FEET[i],
                    float(t[lo]),
                    None if ho is None else float(t[ho]),
                    None if td is None else float(t[td]),
                    kind,
                    strike,
                    float(toe),
                    length,
                )
            )
    return sorted(steps, key=lambda s: s.liftoff_t)
