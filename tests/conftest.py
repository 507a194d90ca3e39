"""Shared fixtures: the generated robot and the paper's scenario (built once per session)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

from bpfps.model import RobotModel, load_dual_arm, load_single_arm
from bpfps.scenario import Scenario, load_scenario

# robot-side set-up kept on disk (bpfps.store): this session's own folder, so that a test
# computes what it checks rather than reading what an earlier run (or its user) stored
_STORE = tempfile.mkdtemp(prefix="bpfps-store-")
os.environ["BPFPS_CACHE_DIR"] = _STORE
atexit.register(shutil.rmtree, _STORE, True)


@pytest.fixture(scope="session")
def dual_arm() -> RobotModel:
    return load_dual_arm()


@pytest.fixture(scope="session")
def single_arm() -> RobotModel:
    return load_single_arm()


@pytest.fixture()
def table5() -> Scenario:
    """A fresh paper-table5 scenario (its own robot, since scenarios widen limits)."""
    return load_scenario("paper-table5")
