"""Independent re-checks of returned paths, by a different code path than the planner's.

The planners' motions are certified (:mod:`bpfps.collision.march`) on each checker's
reduced model, over the pairs left after culling, with distances from the compiled kernel
(or Coal's distance queries). A re-check here shares none of that: it samples the path in
configuration space, puts every sample into the scene's *full* model (all joints, the held
ones at their values) and asks Coal's **collision** query for **every** pair of the scene,
with the safety margin as Coal's security margin, batched in C++ through a Pinocchio
``GeometryPool``. A path passes when no sample collides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bpfps.collision.validators import densify
from bpfps.errors import StaleCheckerError
from bpfps.scene import Scene


@dataclass(frozen=True)
class Recheck:
    """Outcome of a re-check.

    Attributes:
        free: no sample collides.
        resolution_rad: largest joint-space distance between consecutive samples, rad.
        samples: configurations checked.
        first_collision: index (into the samples) of the first colliding one, or -1.
    """

    free: bool
    resolution_rad: float
    samples: int
    first_collision: int = -1

    def __bool__(self) -> bool:
        return self.free


class PathRecheck:
    """Re-checks paths of one joint group of a scene (the other joints held at ``fixed``).

    Args:
        scene: the scene.
        group: the joint group the paths move.
        fixed: full configuration giving the joints outside the group, rad (default: the
            robot's neutral configuration).
        ignore: joint groups whose bodies are left out (as the planner left them out).
    """

    def __init__(
        self, scene: Scene, group: str, fixed: object = None, ignore: tuple[str, ...] = ()
    ) -> None:
        robot = scene.robot
        self.scene = scene
        self.group = robot.group(group)
        self.full = robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
        self.model = robot.model
        self._version = scene.version
        gm = scene.geometry_model
        joints = {j for name in ignore for j in robot.group(name).joint_ids}
        left_out = {
            i
            for i, g in enumerate(gm.geometryObjects)
            if g.parentJoint and joints & set(robot.model.supports[g.parentJoint])
        }
        self.pool = pin.GeometryPool(self.model, gm, 1)
        for gd in self.pool.getGeometryDatas():
            for request in gd.collisionRequests:
                request.security_margin = scene.safety_margin_m
            for k, pair in enumerate(gm.collisionPairs):
                if pair.first in left_out or pair.second in left_out:
                    gd.deactivateCollisionPair(k)

    def configurations(self, states: np.ndarray) -> np.ndarray:
        """Full model configurations (nq, n) of group states (n, group size), as columns."""
        q = np.repeat(self.full[:, None], len(states), axis=1)
        q[self.group.q_indices] = np.asarray(states, dtype=np.float64).T
        return np.asfortranarray(q)

    def collides(self, states: np.ndarray) -> np.ndarray:
        """For each group state, True when some pair of the scene is within the margin."""
        if self.scene.version != self._version:
            raise StaleCheckerError(self.group.name)
        if len(states) == 0:
            return np.zeros(0, dtype=bool)
        return np.asarray(
            pin.computeCollisionsInParallel(1, self.pool, self.configurations(states), True),
            dtype=bool,
        )

    def path(self, path: np.ndarray, resolution: float) -> Recheck:
        """Sample every segment of ``path`` at ``resolution`` rad and check every sample.

        Raises:
            OptionError: ``resolution`` not a finite number > 0.
        """
        samples = densify(np.asarray(path, dtype=np.float64), resolution)
        hits = np.flatnonzero(self.collides(samples))
        first = int(hits[0]) if hits.size else -1
        return Recheck(first < 0, float(resolution), len(samples), first)
