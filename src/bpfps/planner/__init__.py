"""Planners over a state space and a validity checker (OMPL's split).

The same functions plan for a 3-D point among spheres (the paper's §5, in mm), one 6-DOF
arm and the 12-DOF pair (in rad): they only see a :class:`BoxSpace` and a
:class:`ValidityChecker`.
"""

from bpfps.planner.core import (
    BoxSpace,
    Capabilities,
    PlanResult,
    PlanStatus,
    Problem,
    RngLike,
    Tree,
    ValidityChecker,
    make_rng,
    path_length,
)
from bpfps.planner.optimize import cut_corners, shorten_greedy, shorten_partial, shorten_shortcut
from bpfps.planner.options import (
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    PlannerOptions,
    RRTConnectOptions,
    VTRRTOptions,
    ablation_options,
)
from bpfps.planner.pointspace import (
    TABLE3_SPHERES,
    TABLE4_SPHERES,
    PointSphereChecker,
    cup_trap_problem,
    enclosed_goal_problem,
    fibonacci_shell,
    point_space,
    sphere_problem,
    table3_problem,
    table4_problem,
)
from bpfps.planner.rrt import (
    ExtensionRecord,
    ExtensionTrace,
    plan,
    plan_bpfps,
    plan_gbirrt,
    plan_grrt,
    plan_rrt_connect,
    plan_vtrrt,
)

__all__ = [
    "TABLE3_SPHERES",
    "TABLE4_SPHERES",
    "BPFPSOptions",
    "BoxSpace",
    "Capabilities",
    "ExtensionRecord",
    "ExtensionTrace",
    "GBIRRTOptions",
    "GRRTOptions",
    "PlanResult",
    "PlanStatus",
    "PlannerOptions",
    "PointSphereChecker",
    "Problem",
    "RRTConnectOptions",
    "RngLike",
    "Tree",
    "VTRRTOptions",
    "ValidityChecker",
    "ablation_options",
    "cup_trap_problem",
    "cut_corners",
    "enclosed_goal_problem",
    "fibonacci_shell",
    "make_rng",
    "path_length",
    "plan",
    "plan_bpfps",
    "plan_gbirrt",
    "plan_grrt",
    "plan_rrt_connect",
    "plan_vtrrt",
    "point_space",
    "shorten_greedy",
    "shorten_partial",
    "shorten_shortcut",
    "sphere_problem",
    "table3_problem",
    "table4_problem",
]
