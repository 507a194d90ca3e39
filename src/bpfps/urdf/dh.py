"""The PUMA560 Denavit–Hartenberg table of the paper (Table 2) and its collision bodies.

Standard DH: the transform from frame i−1 to frame i is ``Rz(θi)·Tz(di)·Tx(ai)·Rx(αi)``.
Lengths are metres, angles degrees in the table and radians everywhere else.

Ranges are the paper's Table 2 as printed (the SPEC keeps them, including joint 6 at
±266°); a scenario may widen a joint's range for itself and must say so
(see ``scenarios/paper-table5.toml``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DHRow:
    """One row of a standard DH table.

    Attributes:
        d: offset along the previous z axis, in metres.
        a: length along the new x axis, in metres.
        alpha_deg: twist about the new x axis, in degrees.
        lower_deg: lower joint limit, in degrees.
        upper_deg: upper joint limit, in degrees.
    """

    d: float
    a: float
    alpha_deg: float
    lower_deg: float
    upper_deg: float

    @property
    def length(self) -> float:
        """Distance between the origins of frames i−1 and i, in metres."""
        return float(np.hypot(self.d, self.a))


#: The paper's Table 2 (main arm).
PUMA560_DH: tuple[DHRow, ...] = (
    DHRow(d=0.0, a=0.0, alpha_deg=90.0, lower_deg=-160.0, upper_deg=160.0),
    DHRow(d=0.0, a=0.4318, alpha_deg=0.0, lower_deg=-225.0, upper_deg=45.0),
    DHRow(d=0.1500, a=0.0203, alpha_deg=-90.0, lower_deg=-45.0, upper_deg=225.0),
    DHRow(d=0.4318, a=0.0, alpha_deg=90.0, lower_deg=-110.0, upper_deg=170.0),
    DHRow(d=0.0, a=0.0, alpha_deg=-90.0, lower_deg=-100.0, upper_deg=100.0),
    DHRow(d=0.0, a=0.0, alpha_deg=0.0, lower_deg=-266.0, upper_deg=266.0),
)

#: Default capsule radius of each DH link that has length (links 2, 3 and 4), in metres.
#: 0.05 m is the radius the SPEC's reference figures were measured with.
DEFAULT_LINK_RADII_M: dict[int, float] = {2: 0.05, 3: 0.05, 4: 0.05}

#: Wrist/tool body: links 5 and 6 have zero length in the DH table, but a real PUMA has a
#: wrist and a flange. It is a capsule on link 6 from the wrist centre along the tool (z6)
#: axis, of this length and radius, in metres (PUMA560 flange offset ≈ 0.056 m).
DEFAULT_TOOL_LENGTH_M = 0.056
DEFAULT_TOOL_RADIUS_M = 0.03

#: Real PUMA560 link masses (Corke), in kg; only used to give the URDF valid inertias.
PUMA560_MASSES_KG = (1.0, 17.4, 4.8, 0.82, 0.34, 0.09)


def dh_transform(theta: float, row: DHRow) -> np.ndarray:
    """The 4×4 transform ``Rz(θ)·Tz(d)·Tx(a)·Rx(α)`` of one DH row (θ in radians)."""
    ct, st = np.cos(theta), np.sin(theta)
    alpha = np.radians(row.alpha_deg)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, row.a * ct],
            [st, ct * ca, -ct * sa, row.a * st],
            [0.0, sa, ca, row.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
