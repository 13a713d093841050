"""The walking pattern generator of Tazaki et al. (2023): scenarios in, plans out.

from planner import load_scenario, plan
p = plan(load_scenario("scenarios/paper_fig8.toml"))
s = p.sample(1.0)          # PlanSample: CoM, ZMPs, weights, sole-frame poses, contacts
"""

from planner.errors import HeeltoeError, PlannerError, ScenarioError
from planner.plan import Plan, PlanSample, plan
from planner.scenario import Scenario, load_scenario, parse_scenario

__all__ = [
    "HeeltoeError",
    "Plan",
    "PlanSample",
    "PlannerError",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "plan",
]
