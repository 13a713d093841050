"""Replanning and pushes in the real loop (MuJoCo, Pinocchio, the QP), on one short walk.

``talos_short`` (0.2 m steps) pushed forward for 0.1 s at 200 N (20 N s) in the middle of its
second single support: tracked open loop the robot falls; replanning in the loop (the next
footsteps moved) it walks to the end. The
same run checks what the push leaves in the summary, the per-tick records and the MCAP log.
"""

from __future__ import annotations

import numpy as np
import pytest

import models
import scenarios
from planner.scenario import Disturbance, load_scenario
from sim.log.mcap_log import read_log
from sim.run import run_scenario
from sim.runner import RunOptions, Simulation

FORCE = (200.0, 0.0, 0.0)  # N for 0.1 s: 20 N s forward
PUSH = Disturbance("push", None, 2.0, 0.1, FORCE)


@pytest.fixture(scope="module")
def short():
    return load_scenario(scenarios.resolve("talos_short"))


def test_the_push_fells_the_open_loop_walk(short) -> None:
    from planner.plan import plan as make_plan
    from sim.run import scenario_robot

    opt = RunOptions(disturbances=(PUSH,), scenario_path=short.path, records=True)
    sim = Simulation(make_plan(short), scenario_robot(short), short.sole, opt)
    summary = sim.run(step_period_s=short.timing.ssp + short.timing.dsp)
    assert summary["fell"] and summary["replan"]["enabled"] is False
    # the push as applied: 100 ticks of the force on the upper torso, its impulse
    pushed = np.array([r.push_force for r in sim.records])
    assert np.count_nonzero(pushed.any(axis=1)) == 100
    np.testing.assert_allclose(pushed.sum(axis=0) * sim.dt, (20.0, 0.0, 0.0), rtol=1e-12)
    (entry,) = summary["disturbances"]
    assert entry["body"] == "torso_2_link" and entry["ticks"] == 100
    np.testing.assert_allclose(entry["impulse_Ns"], (20.0, 0.0, 0.0))


def test_replanning_survives_the_push_and_logs_it(short, tmp_path) -> None:
    path = tmp_path / "pushed.mcap"
    summary = run_scenario(short, log=str(path), progress=False, pushes=(PUSH,), replan=True)
    assert summary["ended"] == "completed", summary["fall_reason"]
    rp = summary["replan"]
    assert rp["enabled"] and rp["failures"] == 0
    assert rp["reasons"].get("dcm", 0) >= 1  # the push was noticed
    assert rp["footsteps_moved"] >= 1 and rp["footstep_move_m_max"] > 0.05
    assert rp["replan_move_m_max"] > 0.05  # one replan moved a footstep that far
    (entry,) = summary["disturbances"]
    assert entry["t"] == 2.0 and entry["force"] == list(FORCE)
    # the log has the force over the push's 100 ticks, at the pushed body's origin
    log = read_log(path)
    assert log.summary["disturbances"] == summary["disturbances"]
    force, point = log.ts["push_force"], log.ts["push_point"]
    on = force.any(axis=1)
    assert np.count_nonzero(on) == 100
    np.testing.assert_allclose(force[on], np.tile(FORCE, (100, 1)), atol=1e-9)
    np.testing.assert_array_equal(point[~on], 0.0)
    t = log.ts["t"][on]
    assert t[0] == pytest.approx(2.0) and t[-1] == pytest.approx(2.099)
    # the origin of torso_2_link: about a metre up, where the torso is
    assert np.all((point[on, 2] > 0.9) & (point[on, 2] < 1.4))


@pytest.mark.parametrize("name", models.list_robots())
def test_each_robots_replanning_schedule_names_the_schedules_fields(name) -> None:
    from dataclasses import asdict, replace

    from sim.replan import ReplanSchedule, robot_schedule

    robot = models.get_robot(name)
    sched = asdict(robot_schedule(robot))
    default = asdict(ReplanSchedule())
    for key, value in sched.items():
        assert value == robot.replan_schedule.get(key, default[key])
    # a deadband below the trigger's error passes what exceeds it to the planner
    assert sched["dcm_deadband_m"] < sched["dcm_error_m"]
    with pytest.raises(
        ValueError, match=r"g1: replan_schedule: dcm_deadband not allowed; allowed:"
    ):
        robot_schedule(replace(models.get_robot("g1"), replan_schedule={"dcm_deadband": 0.1}))


@pytest.mark.parametrize(
    "change",
    [{}, {"follow_moves": False}, {"swing_speed": 1.5, "freeze_s": 0.1}],
    ids=["defaults", "footsteps-kept", "slow-swing"],
)
def test_a_45_n_s_push_back_is_survived_by_stepping_back_and_walking_on(change):
    """``talos_flat`` pushed back by 450 N for 0.1 s in mid single support (``heeltoe run
    --push 2.55,-450,0``). With the defaults the landing footstep moves back by more than
    0.15 m in one replan and the walk goes on from there with its own steps
    (``follow_moves``): the robot walks to the end, short of the unpushed walk's distance by
    more than the move, and its footsteps end further from the scenario's than any one
    replan moved them. With the
    later footsteps kept where they were, or with the swing box of before (``swing_speed``
    1.5 m/s until ``freeze_s`` 0.1 s before touchdown), it falls."""
    from dataclasses import replace

    from planner.plan import plan as make_plan
    from sim.run import scenario_replan, scenario_robot

    flat = load_scenario(scenarios.resolve("talos_flat"))
    params = replace(scenario_replan(flat), **change)
    push = Disturbance("push", None, 2.55, 0.1, (-450.0, 0.0, 0.0))
    opt = RunOptions(replan=params, disturbances=(push,), scenario_path=flat.path)
    p0 = make_plan(flat)
    sim = Simulation(p0, scenario_robot(flat), flat.sole, opt)
    summary = sim.run(step_period_s=flat.timing.ssp + flat.timing.dsp)
    assert summary["fell"] is bool(change), summary["fall_reason"]
    if not change:
        rp = summary["replan"]
        assert rp["replan_move_m_max"] > 0.15
        # each footstep's distance from the scenario's carries the earlier moves: larger
        assert rp["footstep_move_m_max"] > rp["replan_move_m_max"] + 0.1
        walk = p0.footsteps[-1].x - p0.footsteps[1].x
        assert summary["distance_m"] < walk - 0.15, (summary["distance_m"], walk)
