"""The generated model: FK against the DH product, mirror identity, files, loaders."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from dh_reference import dh_frames, translation

from bpfps.model import URDF_DIR
from bpfps.urdf.generate import model_files

M = np.diag([1.0, -1.0, 1.0, 1.0])


def _random_q(rng, group):
    return rng.uniform(group.lower, group.upper)


def _pose(data, model, frame):
    return data.oMf[model.getFrameId(frame)].homogeneous


def test_single_arm_flange_matches_dh_product_at_500_configurations(single_arm):
    model, data = single_arm.model, single_arm.model.createData()
    rng = np.random.default_rng(1)
    for _ in range(500):
        q = _random_q(rng, single_arm.group("arm"))
        pin.framesForwardKinematics(model, data, q)
        expected = dh_frames(q, np.eye(4))
        got = _pose(data, model, "flange")
        np.testing.assert_allclose(got[:3, 3], expected[6][:3, 3], atol=1e-9)
        np.testing.assert_allclose(got[:3, :3], expected[6][:3, :3], atol=1e-9)


@pytest.mark.parametrize(("arm", "base_y", "mirror"), [("main", 0.5, False), ("slave", -0.5, True)])
def test_dual_arm_frames_match_dh_product_at_500_configurations(dual_arm, arm, base_y, mirror):
    model, data = dual_arm.model, dual_arm.model.createData()
    group = dual_arm.group(arm)
    rng = np.random.default_rng(2)
    for _ in range(500):
        q_full = dual_arm.neutral()
        q = _random_q(rng, group)
        q_full[group.q_indices] = q
        pin.framesForwardKinematics(model, data, q_full)
        expected = dh_frames(q, translation(0, base_y, 0), mirror=mirror)
        got = _pose(data, model, f"{arm}_flange")
        np.testing.assert_allclose(got, expected[6], atol=1e-9)
        # every DH frame origin i is the origin of URDF link i+1 (capsule end points)
        for i in range(6):
            origin = _pose(data, model, f"{arm}_link{i + 1}")[:3, 3]
            np.testing.assert_allclose(origin, expected[i][:3, 3], atol=1e-9)


def test_dual_arm_slave_is_mirror_image_of_main_for_equal_joint_values(dual_arm):
    model, data = dual_arm.model, dual_arm.model.createData()
    main, slave = dual_arm.group("main"), dual_arm.group("slave")
    rng = np.random.default_rng(3)
    lower = np.maximum(main.lower, slave.lower)
    upper = np.minimum(main.upper, slave.upper)
    for _ in range(200):
        q = rng.uniform(lower, upper)
        q_full = dual_arm.neutral()
        q_full[main.q_indices] = q
        q_full[slave.q_indices] = q
        pin.framesForwardKinematics(model, data, q_full)
        for frame in ("flange", "link4", "link6"):
            got = _pose(data, model, f"slave_{frame}")
            np.testing.assert_allclose(got, M @ _pose(data, model, f"main_{frame}") @ M, atol=1e-12)


def test_committed_urdf_files_equal_the_generator_output():
    for name, text in model_files().items():
        committed = (URDF_DIR / name).read_text(encoding="utf-8")
        assert committed == text, f"urdf/{name} drifted from the generator: run `bpfps urdf`"


def test_yourdfpy_loads_the_dual_urdf_and_agrees_on_the_flange(dual_arm):
    robot = yourdfpy.URDF.load(str(URDF_DIR / "dual_puma560.urdf"))
    rng = np.random.default_rng(4)
    model, data = dual_arm.model, dual_arm.model.createData()
    group = dual_arm.group("both")
    for _ in range(20):
        q = _random_q(rng, group)
        robot.update_cfg(dict(zip(group.joints, q, strict=True)))
        pin.framesForwardKinematics(model, data, q)
        for arm in ("main", "slave"):
            np.testing.assert_allclose(
                robot.get_transform(f"{arm}_flange", "world"),
                _pose(data, model, f"{arm}_flange"),
                atol=1e-9,
            )


def test_pinocchio_loads_link_bodies_as_capsules(dual_arm):
    import coal

    names = {g.name: g.geometry for g in dual_arm.collision_model.geometryObjects}
    assert set(names) == {f"{arm}_link{i}_0" for arm in ("main", "slave") for i in (2, 3, 4, 6)}
    assert all(isinstance(g, coal.Capsule) for g in names.values())
    assert names["main_link2_0"].halfLength == pytest.approx(0.4318 / 2)
    assert names["main_link4_0"].radius == pytest.approx(0.05)


def test_srdf_disables_adjacent_pairs_and_keeps_arm_arm_pairs(dual_arm):
    cm = dual_arm.collision_model
    names = [g.name for g in cm.geometryObjects]
    pairs = {frozenset((names[p.first], names[p.second])) for p in cm.collisionPairs}
    assert frozenset(("main_link2_0", "main_link3_0")) not in pairs
    assert frozenset(("main_link4_0", "main_link6_0")) not in pairs
    assert frozenset(("main_link2_0", "main_link4_0")) in pairs
    assert frozenset(("main_link4_0", "slave_link4_0")) in pairs
    assert len(pairs) == 2 * 3 + 16


def test_cli_urdf_writes_the_four_model_files(tmp_path: Path):
    out = tmp_path / "models"
    subprocess.run([sys.executable, "-m", "bpfps.cli", "urdf", "--out", str(out)], check=True)
    assert sorted(p.name for p in out.iterdir()) == sorted(model_files())
    assert (out / "dual_puma560.urdf").read_text() == model_files()["dual_puma560.urdf"]
