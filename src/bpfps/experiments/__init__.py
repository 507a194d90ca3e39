"""The paper's point-space experiments (E1 = Table 3, E2 = Table 4) and planner studies.

matplotlib is imported only when figures are drawn.
"""

from bpfps.experiments.studies import (
    compare_completeness,
    compare_shortening,
    sweep_goal_probability,
)
from bpfps.experiments.tables import (
    PAPER_TABLE3,
    PAPER_TABLE4,
    TableResult,
    TableSpec,
    run_table,
    table_spec,
)

__all__ = [
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "TableResult",
    "TableSpec",
    "compare_completeness",
    "compare_shortening",
    "run_table",
    "sweep_goal_probability",
    "table_spec",
]
