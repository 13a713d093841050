"""Scenario files (TOML): loading and validation into a frozen :class:`Scenario`.

A scenario holds the planner parameters, the sole profile and the walk, either as explicit
footsteps or as a straight-walk generator. The format (every key, unit and default) is
documented in docs/scenarios.md; in short::

    description = "..."                 # optional
    [planner]  com_height, l_flat, k_heel_deg_per_m, k_toe_deg_per_m, h_lift,
               swing_pitch_order (3 | 5, default 5), support_blend_s (s, default 0.01),
               swing_ramp_fraction (0 < a <= 0.5, default 0.5: the cycloid of eq. (15)),
               swing_pivot_blend_s (s, default 0.06),
               optional stage-1 cost weights
               (the fields of planner.com_zmp.ComZmpParams other than l_flat, k_*)
    [sole]     kind = "clothoid" | "circular", l_heel, l_toe, width,
               kappa_heel, kappa_toe (clothoid) | r_heel, r_toe (circular),
               heel_arc_length, toe_arc_length (optional)
    [[footsteps]] foot, x, y, yaw (default 0)   + [timing] ssp, dsp, initial_dsp, final_dsp
      or
    [walk]     step_lengths, lateral_spacing, ssp, dsp, initial_dsp, final_dsp, first_foot
    [robot]    optional, carried through untouched (for the model and the simulation)
    [controller] optional, carried through untouched (overrides of the controller's
               parameters, checked by the simulation: sim.controller_config.scenario_controller)
    [replan]   optional: overrides of planner.replan.ReplanParams (replanning in the loop)
    [[disturbances]] optional: kind = "push", body (default: the robot's upper torso), t,
               duration (s, default 0.1), force = [fx, fy, fz] (N, world); the body is checked
               by the simulation (sim.disturbance)

Every problem raises :class:`planner.errors.ScenarioError` whose one-line message names the
file, the field and what is allowed. This module knows nothing of robots or MuJoCo.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from planner.errors import ScenarioError
from planner.feet import CYCLOID_RAMP_FRACTION, SWING_PITCH_ORDERS
from planner.footsteps import FOOTS, Foot, Footstep, straight_walk
from planner.sole import SOLE_KINDS, SoleProfile, make_sole

if TYPE_CHECKING:
    from planner.com_zmp import ComZmpParams

#: Keys of ``[planner]`` that every scenario must give, with their units.
PLANNER_REQUIRED: dict[str, str] = {
    "com_height": "m",
    "l_flat": "m",
    "k_heel_deg_per_m": "deg/m",
    "k_toe_deg_per_m": "deg/m",
    "h_lift": "m",
}
DEFAULT_SWING_PITCH_ORDER = 5
#: Default C1 blend width (s) of the support foot's contact coordinate (planner.feet).
DEFAULT_SUPPORT_BLEND_S = 0.01
#: ``[planner] swing_pivot_blend_s`` unless given (s)
DEFAULT_SWING_PIVOT_BLEND_S = 0.06
#: ComZmpParams fields that ``[planner]`` gives under their own names (required above).
_PLANNER_SHARED = ("l_flat", "k_heel_deg_per_m", "k_toe_deg_per_m")

#: Sole keys common to both kinds; the kind-specific ones follow.
SOLE_COMMON_REQUIRED = ("l_heel", "l_toe", "width")
SOLE_KIND_REQUIRED: dict[str, tuple[str, ...]] = {
    "clothoid": ("kappa_heel", "kappa_toe"),
    "circular": ("r_heel", "r_toe"),
}
SOLE_OPTIONAL = ("heel_arc_length", "toe_arc_length")
_SOLE_UNITS = {"kappa_heel": "rad/m^2", "kappa_toe": "rad/m^2"}

TIMING_KEYS = ("ssp", "dsp", "initial_dsp", "final_dsp")
WALK_KEYS = ("step_lengths", "lateral_spacing", *TIMING_KEYS, "first_foot")
FOOTSTEP_KEYS = ("foot", "x", "y", "yaw")
TOP_LEVEL_KEYS = (
    "description", "planner", "sole", "footsteps", "timing", "walk", "robot", "controller",
    "replan", "disturbances",
)  # fmt: skip
#: ``kind`` values of ``[[disturbances]]``
DISTURBANCE_KINDS = ("push",)
DISTURBANCE_KEYS = ("kind", "body", "t", "duration", "force")
#: duration of a push when ``[[disturbances]]`` does not give one (s)
DEFAULT_PUSH_DURATION_S = 0.1


@dataclass(frozen=True)
class PlannerSettings:
    """The ``[planner]`` table.

    Attributes:
        com_height: CoM height h above the ground (m).
        l_flat: step length up to which the walk is flat-footed, eq. (19) (m).
        k_heel_deg_per_m: heel-strike pitch per metre of step beyond l_flat, eq. (19).
        k_toe_deg_per_m: toe-off pitch per metre of step beyond l_flat, eq. (19).
        h_lift: swing height of the footbase, eq. (15) (m).
        swing_pitch_order: order of the swing-foot pitch polynomial, 3 or 5 (Section 3.3).
        support_blend_s: width of the C1 blend of the support foot's d(t) at the knots
            inside a support (s); 0 follows eq. (17) exactly (``planner.feet``).
        swing_ramp_fraction: fraction of the swing over which the footbase's horizontal rate
            ramps up (and, at the end, down); 0.5 is the cycloid of eq. (15), smaller values
            cruise in between (``planner.feet.swing_progress``).
        swing_pivot_blend_s: width of the blend of the swing foot's pivot from the toe end
            to the heel end of the flat section where its pitch crosses zero (s); 0 switches
            at once (``planner.feet``).
        cost: overrides of ``planner.com_zmp.ComZmpParams`` fields (name, value), sorted.
    """

    com_height: float
    l_flat: float
    k_heel_deg_per_m: float
    k_toe_deg_per_m: float
    h_lift: float
    swing_pitch_order: int = DEFAULT_SWING_PITCH_ORDER
    support_blend_s: float = DEFAULT_SUPPORT_BLEND_S
    swing_ramp_fraction: float = CYCLOID_RAMP_FRACTION
    swing_pivot_blend_s: float = DEFAULT_SWING_PIVOT_BLEND_S
    cost: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Timing:
    """Phase durations (s): single support, double support, first and last double support."""

    ssp: float
    dsp: float
    initial_dsp: float
    final_dsp: float


@dataclass(frozen=True)
class Walk:
    """The ``[walk]`` generator as given (the footsteps it produced are on the Scenario).

    Attributes:
        step_lengths: forward distance from each footstep to the next (m), after the two
            initial footsteps.
        lateral_spacing: distance between the feet across the walk (m).
        first_foot: ``"right"`` or ``"left"``, the foot that moves first.
    """

    step_lengths: tuple[float, ...]
    lateral_spacing: float
    first_foot: Foot


@dataclass(frozen=True)
class Disturbance:
    """One ``[[disturbances]]`` entry: a push applied by the run loop.

    Attributes:
        kind: ``"push"``: a force at the origin of a body of the robot.
        body: the body (a link of the robot: MuJoCo body / URDF link name), or None for the
            robot's upper torso (the body its last torso joint moves; Talos: torso_2_link).
        t: start time (s), from the start of the walk.
        duration: how long the force acts (s).
        force: (fx, fy, fz) world frame (N).
    """

    kind: str
    body: str | None
    t: float
    duration: float
    force: tuple[float, float, float]

    @property
    def impulse(self) -> tuple[float, float, float]:
        """force x duration (N s)."""
        fx, fy, fz = self.force
        return (fx * self.duration, fy * self.duration, fz * self.duration)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes:
        path: the file it came from (``"<string>"`` for text).
        text: the raw TOML text (logs store it).
        planner: the ``[planner]`` table.
        sole: the sole profile of ``[sole]``.
        footsteps: the global footstep sequence (0, 1: initial stance).
        timing: the phase durations.
        walk: the ``[walk]`` table if the footsteps came from it, else None.
        robot: the ``[robot]`` table as parsed (empty if absent), for later stages.
        description: the optional top-level ``description``.
        controller: the ``[controller]`` table as parsed (empty if absent), for later stages.
        replan: the ``[replan]`` overrides of ``planner.replan.ReplanParams`` (name, value),
            sorted.
        disturbances: the ``[[disturbances]]``, in the file's order.
    """

    path: str
    text: str
    planner: PlannerSettings
    sole: SoleProfile
    footsteps: tuple[Footstep, ...]
    timing: Timing
    walk: Walk | None = None
    robot: dict[str, Any] = field(default_factory=dict, hash=False)
    description: str = ""
    controller: dict[str, Any] = field(default_factory=dict, hash=False)
    replan: tuple[tuple[str, float], ...] = ()
    disturbances: tuple[Disturbance, ...] = ()

    @property
    def name(self) -> str:
        """The file name without directory and suffix."""
        return Path(self.path).stem


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises:
        ScenarioError: missing file, bad TOML, or any key that is unknown, missing, of the wrong
            type or out of range; the message names the file and the field.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(path), "file", "not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "file", f"cannot be read ({exc})") from None
    return parse_scenario(text, str(path))


def parse_scenario(text: str, path: str = "<string>") -> Scenario:
    """Validate scenario TOML ``text`` (``path`` names it in errors); see :func:`load_scenario`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "toml", f"not valid TOML ({exc})") from None
    v = _Validator(path)
    v.keys(doc, "", TOP_LEVEL_KEYS, ("planner", "sole"))
    description = ""
    if "description" in doc:
        if not isinstance(doc["description"], str):
            v.fail("description", f"must be a string, got {_show(doc['description'])}")
        description = doc["description"]

    sole = v.sole(v.table(doc, "sole"))
    planner = v.planner(v.table(doc, "planner"))

    walk: Walk | None = None
    has_steps, has_walk = "footsteps" in doc, "walk" in doc
    if has_steps == has_walk:
        v.fail(
            "footsteps/walk",
            "give exactly one of [[footsteps]] (with [timing]) or [walk]",
        )
    if has_walk:
        if "timing" in doc:
            v.fail("timing", "not allowed with [walk] (its durations go in [walk])")
        walk, timing, footsteps = v.walk(v.table(doc, "walk"))
    else:
        if "timing" not in doc:
            v.fail(
                "timing",
                "missing; [[footsteps]] needs a [timing] table with " + ", ".join(TIMING_KEYS),
            )
        footsteps = v.footsteps(doc["footsteps"])
        timing = v.timing(v.table(doc, "timing"), "timing")

    robot, controller = v.passthrough(doc, "robot"), v.passthrough(doc, "controller")

    v.reachable_pitch(planner, sole, footsteps)
    replan = v.replan(v.table(doc, "replan")) if "replan" in doc else ()
    disturbances = v.disturbances(doc.get("disturbances"), footsteps, timing)
    return Scenario(
        path, text, planner, sole, footsteps, timing, walk, robot, description, controller,
        replan, disturbances,
    )  # fmt: skip


#: ``[replan]`` keys that are shares of a time left: >= 0 and < 1
REPLAN_FRACTIONS = ("move_lead",)


def replan_keys() -> dict[str, Any]:
    """``[replan]`` keys: the ``planner.replan.ReplanParams`` fields -> default."""
    from planner.replan import ReplanParams

    return {f.name: f.default for f in dataclasses.fields(ReplanParams)}


def walk_duration(footsteps: tuple[Footstep, ...], timing: Timing) -> float:
    """The walk's duration (s): the end of its last phase (``planner.phases``)."""
    from planner.phases import make_phases, total_duration

    tm = timing
    return total_duration(make_phases(footsteps, tm.ssp, tm.dsp, tm.initial_dsp, tm.final_dsp))


def com_zmp_params(settings: PlannerSettings) -> ComZmpParams:
    """The ``planner.com_zmp.ComZmpParams`` of a ``[planner]`` table (defaults for the rest)."""
    from planner.com_zmp import ComZmpParams

    cost: dict[str, Any] = dict(settings.cost)  # each value checked against its field's type
    return ComZmpParams(
        l_flat=settings.l_flat,
        k_heel_deg_per_m=settings.k_heel_deg_per_m,
        k_toe_deg_per_m=settings.k_toe_deg_per_m,
        **cost,
    )


def cost_keys() -> dict[str, Any]:
    """Optional ``[planner]`` cost keys: ComZmpParams fields (except l_flat, k_*) -> default."""
    from planner.com_zmp import ComZmpParams

    out = {}
    for f in dataclasses.fields(ComZmpParams):
        if f.name not in _PLANNER_SHARED:
            out[f.name] = f.default
    return out


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class _Validator:
    """Checks of parsed TOML values that raise :class:`ScenarioError` for one file."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, field_name: str, problem: str) -> NoReturn:
        raise ScenarioError(self.path, field_name, problem)

    def passthrough(self, doc: Mapping[str, Any], name: str) -> dict[str, Any]:
        """An optional table the planner carries untouched for later stages (a copy; empty if
        absent)."""
        return copy.deepcopy(self.table(doc, name)) if name in doc else {}

    def table(self, doc: Mapping[str, Any], name: str) -> dict[str, Any]:
        value = doc[name]
        if not isinstance(value, dict):
            self.fail(name, f"must be a table [{name}], got {_show(value)}")
        return value

    def keys(
        self,
        table: Mapping[str, Any],
        prefix: str,
        allowed: tuple[str, ...],
        required: tuple[str, ...] = (),
    ) -> None:
        where = prefix.rstrip(".") or "top level"
        for key in table:
            if key not in allowed:
                self.fail(
                    f"{prefix}{key}",
                    f"unknown key in {where}; allowed: {', '.join(allowed)}",
                )
        for key in required:
            if key not in table:
                self.fail(f"{prefix}{key}", f"missing; {where} requires {', '.join(required)}")

    def number(
        self,
        value: Any,
        field_name: str,
        unit: str,
        *,
        gt: float | None = None,
        ge: float | None = None,
    ) -> float:
        """A finite float (TOML int or float, not bool) with an optional lower bound."""
        rule = ""
        if gt is not None:
            rule = f" > {gt:g}"
        elif ge is not None:
            rule = f" >= {ge:g}"
        allowed = f"a finite number{rule} ({unit})"
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(field_name, f"must be {allowed}, got {_show(value)}")
        x = float(value)
        if not math.isfinite(x):
            self.fail(field_name, f"must be {allowed}, got {_show(value)}")
        if (gt is not None and not x > gt) or (ge is not None and not x >= ge):
            self.fail(field_name, f"must be {allowed}, got {x:g}")
        return x

    def foot(self, value: Any, field_name: str) -> Foot:
        if value not in FOOTS:
            self.fail(field_name, f'must be "right" or "left", got {_show(value)}')
        return value

    # -- tables ---------------------------------------------------------------------------
    def planner(self, t: dict[str, Any]) -> PlannerSettings:
        costs = cost_keys()
        allowed = (
            *PLANNER_REQUIRED, "swing_pitch_order", "support_blend_s", "swing_ramp_fraction",
            "swing_pivot_blend_s", *costs,
        )  # fmt: skip
        self.keys(t, "planner.", allowed, tuple(PLANNER_REQUIRED))
        vals = {}
        for key, unit in PLANNER_REQUIRED.items():
            positive = key in ("com_height", "h_lift")
            vals[key] = self.number(
                t[key],
                f"planner.{key}",
                unit,
                gt=0.0 if positive else None,
                ge=None if positive else 0.0,
            )
        order = t.get("swing_pitch_order", DEFAULT_SWING_PITCH_ORDER)
        if isinstance(order, bool) or order not in SWING_PITCH_ORDERS:
            self.fail("planner.swing_pitch_order", f"must be 3 or 5, got {_show(order)}")
        blend = self.number(
            t.get("support_blend_s", DEFAULT_SUPPORT_BLEND_S), "planner.support_blend_s", "s",
            ge=0.0,
        )  # fmt: skip
        pivot = self.number(
            t.get("swing_pivot_blend_s", DEFAULT_SWING_PIVOT_BLEND_S),
            "planner.swing_pivot_blend_s", "s", ge=0.0,
        )  # fmt: skip
        ramp = self.number(
            t.get("swing_ramp_fraction", CYCLOID_RAMP_FRACTION), "planner.swing_ramp_fraction",
            "fraction of the swing", gt=0.0,
        )  # fmt: skip
        if ramp > CYCLOID_RAMP_FRACTION:
            self.fail(
                "planner.swing_ramp_fraction",
                f"must be > 0 and <= 0.5 (0.5: the cycloid of eq. (15)), got {_show(ramp)}",
            )
        cost: list[tuple[str, float]] = []
        for key in sorted(set(t) & set(costs)):
            default = costs[key]
            fname = f"planner.{key}"
            if isinstance(default, bool):
                if not isinstance(t[key], bool):
                    self.fail(fname, f"must be true or false, got {_show(t[key])}")
                cost.append((key, t[key]))
            elif isinstance(default, int):
                if isinstance(t[key], bool) or not isinstance(t[key], int) or t[key] < 1:
                    self.fail(fname, f"must be an integer >= 1, got {_show(t[key])}")
                cost.append((key, t[key]))
            else:
                cost.append((key, self.number(t[key], fname, "see docs/scenarios.md", ge=0.0)))
        return PlannerSettings(
            **vals,
            swing_pitch_order=int(order),
            support_blend_s=blend,
            swing_ramp_fraction=ramp,
            swing_pivot_blend_s=pivot,
            cost=tuple(cost),
        )

    def sole(self, t: dict[str, Any]) -> SoleProfile:
        kind = t.get("kind")
        if kind not in SOLE_KINDS:
            self.fail(
                "sole.kind",
                f"must be one of {', '.join(map(repr, sorted(SOLE_KINDS)))}, got {_show(kind)}",
            )
        assert isinstance(kind, str)  # one of SOLE_KINDS
        required = (*SOLE_COMMON_REQUIRED, *SOLE_KIND_REQUIRED[kind])
        self.keys(t, "sole.", ("kind", *required, *SOLE_OPTIONAL), required)
        params = {}
        for key in required + SOLE_OPTIONAL:
            if key not in t:
                continue
            unit = _SOLE_UNITS.get(key, "m")
            flat = key in ("l_heel", "l_toe")
            params[key] = self.number(
                t[key], f"sole.{key}", unit, gt=None if flat else 0.0, ge=0.0 if flat else None
            )
        try:
            return make_sole(kind, **params)
        except ValueError as exc:  # defensive: the checks above should have caught it
            self.fail("sole", str(exc))
            raise  # unreachable

    def timing(self, t: dict[str, Any], prefix: str) -> Timing:
        if prefix == "timing":
            self.keys(t, "timing.", TIMING_KEYS, TIMING_KEYS)
        vals = {k: self.number(t[k], f"{prefix}.{k}", "s", gt=0.0) for k in TIMING_KEYS}
        return Timing(**vals)

    def walk(self, t: dict[str, Any]) -> tuple[Walk, Timing, tuple[Footstep, ...]]:
        self.keys(t, "walk.", WALK_KEYS, WALK_KEYS)
        raw = t["step_lengths"]
        if not isinstance(raw, list) or not raw:
            self.fail(
                "walk.step_lengths", f"must be a non-empty list of numbers (m), got {_show(raw)}"
            )
        lengths = tuple(self.number(x, f"walk.step_lengths[{j}]", "m") for j, x in enumerate(raw))
        spacing = self.number(t["lateral_spacing"], "walk.lateral_spacing", "m", gt=0.0)
        first = self.foot(t["first_foot"], "walk.first_foot")
        timing = self.timing(t, "walk")
        return Walk(lengths, spacing, first), timing, straight_walk(lengths, spacing, first)

    def footsteps(self, raw: Any) -> tuple[Footstep, ...]:
        if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
            self.fail("footsteps", "must be an array of tables [[footsteps]]")
        if len(raw) < 3:
            self.fail("footsteps", f"need at least 3 (2 initial + 1 step), got {len(raw)}")
        steps: list[Footstep] = []
        for j, t in enumerate(raw):
            pre = f"footsteps[{j}]."
            self.keys(t, pre, FOOTSTEP_KEYS, ("foot", "x", "y"))
            foot = self.foot(t["foot"], pre + "foot")
            if j > 0 and foot == steps[-1].foot:
                self.fail(
                    pre + "foot",
                    f"{foot} twice in a row (footsteps {j - 1} and {j}); feet must alternate",
                )
            x = self.number(t["x"], pre + "x", "m")
            y = self.number(t["y"], pre + "y", "m")
            yaw = self.number(t.get("yaw", 0.0), pre + "yaw", "rad")
            steps.append(Footstep(foot, x, y, yaw))
        return tuple(steps)

    def replan(self, t: dict[str, Any]) -> tuple[tuple[str, float], ...]:
        """``[replan]``: numbers >= 0 (integers >= 0 for integer fields, true / false for
        switches) by field name."""
        keys = replan_keys()
        self.keys(t, "replan.", tuple(keys))
        out: list[tuple[str, float]] = []
        for key in sorted(t):
            name = f"replan.{key}"
            if isinstance(keys[key], bool):
                if not isinstance(t[key], bool):
                    self.fail(name, f"must be true or false, got {_show(t[key])}")
                out.append((key, t[key]))
            elif isinstance(keys[key], int):
                v = t[key]
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    self.fail(name, f"must be an integer >= 0, got {_show(v)}")
                out.append((key, v))
            else:
                v = self.number(t[key], name, "see docs/planner.md", ge=0.0)
                if key in REPLAN_FRACTIONS and v >= 1.0:
                    self.fail(name, f"must be >= 0 and < 1, got {v:g}")
                out.append((key, v))
        return tuple(out)

    def disturbances(
        self, raw: Any, footsteps: tuple[Footstep, ...], timing: Timing
    ) -> tuple[Disturbance, ...]:
        """``[[disturbances]]``: kind, body, t (within the walk), duration > 0, force (3)."""
        if raw is None:
            return ()
        if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
            self.fail("disturbances", "must be an array of tables [[disturbances]]")
        end = walk_duration(footsteps, timing)
        out = []
        for j, t in enumerate(raw):
            pre = f"disturbances[{j}]."
            self.keys(t, pre, DISTURBANCE_KEYS, ("kind", "t", "force"))
            kind = t["kind"]
            if kind not in DISTURBANCE_KINDS:
                allowed = ", ".join(map(repr, DISTURBANCE_KINDS))
                self.fail(pre + "kind", f"must be one of {allowed}, got {_show(kind)}")
            body = t.get("body")
            if body is not None and (not isinstance(body, str) or not body):
                self.fail(pre + "body", f"must be a body name (string), got {_show(body)}")
            start = self.number(t["t"], pre + "t", "s", ge=0.0)
            if start >= end:
                self.fail(pre + "t", f"{start:g} s is past the end of the walk ({end:g} s)")
            duration = self.number(
                t.get("duration", DEFAULT_PUSH_DURATION_S), pre + "duration", "s", gt=0.0
            )
            force = t["force"]
            if not isinstance(force, list) or len(force) != 3:
                self.fail(pre + "force", f"must be [fx, fy, fz] (N, world), got {_show(force)}")
            fx, fy, fz = (self.number(x, f"{pre}force[{i}]", "N") for i, x in enumerate(force))
            out.append(Disturbance(kind, body, start, duration, (fx, fy, fz)))
        return tuple(out)

    def reachable_pitch(
        self, planner: PlannerSettings, sole: SoleProfile, footsteps: tuple[Footstep, ...]
    ) -> None:
        """The eq. (19) limits must be reachable by the sole (tip pitch minus the margin)."""
        from planner.bounds import pitch_limits_eq19
        from planner.footsteps import step_lengths

        margin_deg = dict(planner.cost).get("pitch_margin_deg", cost_keys()["pitch_margin_deg"])
        lower, upper = pitch_limits_eq19(
            footsteps, planner.l_flat, planner.k_heel_deg_per_m, planner.k_toe_deg_per_m
        )
        ls = step_lengths(footsteps)
        i_toe, i_heel = int(upper.argmax()), int(lower.argmin())
        for side, i, lim, tip, arc, where in (
            ("toe", i_toe, float(upper[i_toe]), sole.max_pitch_toe, "toe_arc_length",
             f"its toe-off before the {ls[i_toe]:.2f} m step to footstep {i_toe + 1}"),
            ("heel", i_heel, float(-lower[i_heel]), sole.max_pitch_heel, "heel_arc_length",
             f"its heel strike after the {ls[max(i_heel - 1, 0)]:.2f} m step from footstep "
             f"{i_heel - 1}"),
        ):  # fmt: skip
            reach = math.degrees(tip) - margin_deg
            if math.degrees(lim) > reach + 1e-9:
                self.fail(
                    f"planner.k_{side}_deg_per_m",
                    f"the {side} pitch limit of eq. (19) reaches {math.degrees(lim):.1f} deg at "
                    f"footstep {i} ({footsteps[i].foot}: {where}) but "
                    f"the {sole.kind} sole reaches {reach:.1f} deg (tip "
                    f"{math.degrees(tip):.1f} deg minus pitch_margin_deg {margin_deg:g}); "
                    f"lower k_{side}_deg_per_m or raise l_flat or sole.{arc}",
                )
