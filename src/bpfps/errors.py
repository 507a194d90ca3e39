"""Every exception bpfps raises, each carrying the offending values.

Misuse of the API (a configuration of the wrong shape, a value outside a joint's range,
an unknown name, a malformed model file, an option outside its range) raises one of
these. Planning *failure* is never an exception: it is reported in a ``PlanResult``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


class BpfpsError(Exception):
    """Base class of every error raised by bpfps."""


class ConfigurationShapeError(BpfpsError, ValueError):
    """A configuration has the wrong shape or length."""

    def __init__(self, what: str, expected: int, got: tuple[int, ...]) -> None:
        self.what = what
        self.expected = expected
        self.got = got
        super().__init__(
            f"{what}: expected a 1-D array of {expected} values, got an array of shape {got}"
        )


class NonFiniteConfigurationError(BpfpsError, ValueError):
    """A configuration holds NaN or infinite values."""

    def __init__(self, what: str, indices: list[int], values: list[float]) -> None:
        self.what = what
        self.indices = indices
        self.values = values
        pairs = ", ".join(f"[{i}]={v}" for i, v in zip(indices, values, strict=True))
        super().__init__(f"{what}: values must be finite, got {pairs}")


class JointLimitError(BpfpsError, ValueError):
    """A joint value lies outside the joint's range.

    Attributes give the arm, the joint, the value and the range, in the joint's unit
    (``unit``: ``"rad"`` for a revolute joint, ``"m"`` for a prismatic one).
    """

    def __init__(
        self, arm: str, joint: str, value: float, lower: float, upper: float, unit: str = "rad"
    ) -> None:
        self.arm = arm
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        self.unit = unit
        text = (
            f"arm {arm!r}, joint {joint!r}: value {value:.6g} {unit} "
            f"is outside its range [{lower:.6g}, {upper:.6g}] {unit}"
        )
        if unit == "rad":
            text = (
                f"arm {arm!r}, joint {joint!r}: value {value:.6g} rad "
                f"({np.degrees(value):.4g} deg) is outside its range "
                f"[{lower:.6g}, {upper:.6g}] rad "
                f"([{np.degrees(lower):.4g}, {np.degrees(upper):.4g}] deg)"
            )
        super().__init__(text)


class OutOfBoundsError(BpfpsError, ValueError):
    """A state lies outside the bounds of a planning space."""

    def __init__(self, what: str, index: int, value: float, lower: float, upper: float) -> None:
        self.what = what
        self.index = index
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"{what}: coordinate [{index}] = {value:.6g} is outside the bounds "
            f"[{lower:.6g}, {upper:.6g}]"
        )


class UnknownNameError(BpfpsError, KeyError):
    """A group, obstacle, frame, scenario or planner name that does not exist."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        super().__init__(f"unknown {kind} {name!r}; valid names: {', '.join(self.valid) or '-'}")

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return str(self.args[0])


class DuplicateNameError(BpfpsError, ValueError):
    """An obstacle (or other named item) is added under a name that is already taken."""

    def __init__(self, kind: str, name: str) -> None:
        self.kind = kind
        self.name = name
        super().__init__(f"{kind} {name!r} already exists; remove it first or pick another name")


class StaleCheckerError(BpfpsError, RuntimeError):
    """A checker is used after its scene changed (an obstacle added or removed)."""

    def __init__(self, group: str) -> None:
        self.group = group
        super().__init__(
            f"this checker of group {group!r} belongs to an earlier version of its scene "
            "(an obstacle or a joint range changed since); get a new one with scene.checker(...)"
        )


class ModelFileError(BpfpsError, ValueError):
    """A URDF/SRDF/scenario file is malformed, unsafe or inconsistent."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class OptionError(BpfpsError, ValueError):
    """An option or argument value outside its allowed range."""

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"{name} = {value!r} is not allowed: {allowed}")


class TrajectoryError(BpfpsError, ValueError):
    """A path cannot be timed: bad waypoints or limits, or the solver failed."""


def within(q: object, size: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray | None:
    """``q`` as a float64 vector when it is one of ``size`` finite values, each within its
    bounds (inclusive); else None, and the caller's full check says what is wrong.

    The fast path of a validation made on every call of a plan: plain floats compared one
    by one cost ≈ 1.5 µs on a handful of joints, numpy's comparisons and reductions ≈ 6 µs.
    A NaN fails every comparison, an infinity the finite test, so neither passes here.
    """
    if type(q) is not np.ndarray or q.dtype != np.float64 or q.shape != (size,):
        try:
            q = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError):
            return None
        if q.shape != (size,):
            return None
    for v, lo, hi in zip(q.tolist(), lower.tolist(), upper.tolist(), strict=True):
        if not (lo <= v <= hi and -math.inf < v < math.inf):
            return None
    return q


def as_configuration(q: object, size: int, what: str = "configuration") -> np.ndarray:
    """Return ``q`` as a float64 vector of ``size`` values, or raise.

    Raises:
        ConfigurationShapeError: if ``q`` is not 1-D of length ``size``.
        NonFiniteConfigurationError: if ``q`` holds NaN or inf.
    """
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigurationShapeError(what, size, ()) from exc
    if arr.shape != (size,):
        raise ConfigurationShapeError(what, size, tuple(arr.shape))
    if not np.isfinite(arr).all():  # the method: a validation on every call of a plan
        bad = [int(i) for i in np.flatnonzero(~np.isfinite(arr))]
        raise NonFiniteConfigurationError(what, bad, [float(arr[i]) for i in bad])
    return arr
