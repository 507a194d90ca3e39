"""Potential-field heuristics for joint space (the planners' obstacle repulsion).

A planner heuristic, not a validity question, so it lives here and not in the checker:
:class:`WitnessRepulsion` turns the witness points of the closest obstacle / other-arm pair
(Coal) into the joint-space direction that increases the clearance fastest, through the
Jacobians of the two bodies at their witness points (Cartesian potential-field steering).
It implements the planners' ``ClearanceField`` protocol (``clearance`` and ``repulsion``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from bpfps.checker import GroupChecker


class WitnessRepulsion:
    """Clearance and repulsion direction of a group, from Coal's witness points.

    Args:
        checker: the group's checker (its model and Coal back-end are reused).
    """

    def __init__(self, checker: GroupChecker) -> None:
        self.checker = checker
        self._data: pin.Data | None = None  # made on the first repulsion asked for

    @property
    def data(self) -> pin.Data:
        if self._data is None:
            self._data = self.checker.model.createData()
        return self._data

    def clearance(self, q: np.ndarray) -> float:
        """Distance minus margin to the nearest obstacle or other-arm body, m."""
        return self.checker.clearance(q)

    def repulsion(self, q: np.ndarray) -> np.ndarray:
        """Unit joint-space direction that increases the external clearance fastest.

        Zero when there is no external pair or the closest one cannot be moved.
        """
        checker = self.checker
        closest = checker.external_closest(q)
        grad = np.zeros(checker.group.size)
        if closest is None:
            return grad
        model, data = checker.model, self.data
        pin.computeJointJacobians(model, data, checker.full(q))
        objects = checker.geometry_model.geometryObjects
        first, second = closest.geometry
        for geom_index, witness, away in (
            (first, closest.point_a, -closest.normal),
            (second, closest.point_b, closest.normal),
        ):
            joint = objects[geom_index].parentJoint
            if joint == 0:
                continue
            jac = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.WORLD)
            # d(away·p)/dq = away·(v_origin + ω × p) = away·J_lin + (p × away)·J_ang
            grad += (away @ jac[:3] + np.cross(witness, away) @ jac[3:])[checker._idx]
        norm = float(np.linalg.norm(grad))
        return grad / norm if norm > 0 else grad
