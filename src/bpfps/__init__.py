"""bpfps: dual-manipulator path planning with BPFPS-RRT on Pinocchio + Coal.

The names a user starts with, imported on first use (``import bpfps`` itself loads
nothing heavy)::

    import bpfps

    scenario = bpfps.load_scenario("paper-table5")
    plan = bpfps.plan_dual(scenario.scene, scenario.starts, scenario.goals, rng=0)
    print(plan.status, plan.duration_s)

Scenes and robots: :func:`load_scenario`, :func:`load_robot`, :func:`load_example_robot`,
:func:`load_spherized_robot`, :func:`load_dual_arm`, :class:`Scene` with :class:`Sphere`,
:class:`Box`, :class:`Capsule`. Planning: :func:`plan_arm` (one group), :func:`plan_dual`
(both arms) with :class:`DualArmOptions`, :func:`plan_group` (any robot's group, timed
and replayed), :func:`plan` (a :class:`~bpfps.planner.Problem`) and the planners' options
(:class:`BPFPSOptions`, :class:`RRTConnectOptions`, :class:`GRRTOptions`,
:class:`VTRRTOptions`, :class:`GBIRRTOptions`); results: :class:`PlanResult`,
:class:`PlanStatus`, :func:`load_plan`. Drawing: :mod:`bpfps.viz`. Errors:
:mod:`bpfps.errors`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Public name → the module that defines it.
_NAMES = {
    "load_scenario": "bpfps.scenario",
    "shipped_scenarios": "bpfps.scenario",
    "Scenario": "bpfps.scenario",
    "load_robot": "bpfps.model",
    "load_example_robot": "bpfps.model",
    "load_spherized_robot": "bpfps.model",
    "load_dual_arm": "bpfps.model",
    "RobotModel": "bpfps.model",
    "Scene": "bpfps.scene",
    "Sphere": "bpfps.scene",
    "Box": "bpfps.scene",
    "Capsule": "bpfps.scene",
    "plan_arm": "bpfps.jointspace",
    "ArmPlan": "bpfps.jointspace",
    "plan_dual": "bpfps.dualarm.plan",
    "plan_group": "bpfps.dualarm.plan",
    "DualArmOptions": "bpfps.dualarm.plan",
    "DualPlan": "bpfps.dualarm.plan",
    "load_plan": "bpfps.dualarm.io",
    "plan": "bpfps.planner",
    "Problem": "bpfps.planner",
    "PlanResult": "bpfps.planner",
    "PlanStatus": "bpfps.planner",
    "BPFPSOptions": "bpfps.planner",
    "RRTConnectOptions": "bpfps.planner",
    "GRRTOptions": "bpfps.planner",
    "VTRRTOptions": "bpfps.planner",
    "GBIRRTOptions": "bpfps.planner",
    "BpfpsError": "bpfps.errors",
}
#: Subpackages reachable as attributes (``bpfps.viz``, ``bpfps.errors``).
_MODULES = ("viz", "errors", "planner", "dualarm", "experiments")

__all__ = [
    "ArmPlan",
    "BPFPSOptions",
    "Box",
    "BpfpsError",
    "Capsule",
    "DualArmOptions",
    "DualPlan",
    "GBIRRTOptions",
    "GRRTOptions",
    "PlanResult",
    "PlanStatus",
    "Problem",
    "RRTConnectOptions",
    "RobotModel",
    "Scenario",
    "Scene",
    "Sphere",
    "VTRRTOptions",
    "dualarm",
    "errors",
    "experiments",
    "load_dual_arm",
    "load_example_robot",
    "load_plan",
    "load_robot",
    "load_scenario",
    "load_spherized_robot",
    "plan",
    "plan_arm",
    "plan_dual",
    "plan_group",
    "planner",
    "shipped_scenarios",
    "viz",
]


def __getattr__(name: str) -> object:
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(f"bpfps.{name}")
    else:
        raise AttributeError(f"module 'bpfps' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from bpfps import dualarm, errors, experiments, planner, viz
    from bpfps.dualarm.io import load_plan
    from bpfps.dualarm.plan import DualArmOptions, DualPlan, plan_dual, plan_group
    from bpfps.errors import BpfpsError
    from bpfps.jointspace import ArmPlan, plan_arm
    from bpfps.model import (
        RobotModel,
        load_dual_arm,
        load_example_robot,
        load_robot,
        load_spherized_robot,
    )
    from bpfps.planner import (
        BPFPSOptions,
        GBIRRTOptions,
        GRRTOptions,
        PlanResult,
        PlanStatus,
        Problem,
        RRTConnectOptions,
        VTRRTOptions,
        plan,
    )
    from bpfps.scenario import Scenario, load_scenario, shipped_scenarios
    from bpfps.scene import Box, Capsule, Scene, Sphere
