"""Robot-side set-up kept on disk (bpfps.store): found again by a later process, equal to
what is computed, and never trusted beyond a recomputation."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from bpfps import store


@pytest.fixture()
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv("BPFPS_CACHE_DIR", str(tmp_path))
    return tmp_path


def test_values_come_back_and_a_code_change_or_a_bad_file_is_a_miss(folder):
    key, sources = b"some robot", (__file__,)
    value = np.array([1.0, np.pi, -0.0, 1e-300])
    store.store_array("probe", key, sources, value)
    back = store.load_array("probe", key, sources)
    assert back is not None and back.tobytes() == value.tobytes()
    assert store.load_array("probe", b"another robot", sources) is None
    assert store.load_array("probe", key, (os.__file__,)) is None  # other code: unseen
    store.store_json("probe", key, sources, [["a", 0.25], ["b", None]])
    assert store.load_json("probe", key, sources) == [["a", 0.25], ["b", None]]
    for path in folder.iterdir():  # every file damaged: misses, not errors
        path.write_bytes(b"\x93NUMPY garbage")
    assert store.load_array("probe", key, sources) is None
    assert store.load_json("probe", key, sources) is None


def test_a_pickle_in_the_folder_is_never_loaded(folder):
    """A stored array is read without pickles: an object array planted under a value's
    name is a miss (it would run code if unpickled)."""
    import io

    key, sources = b"k", (__file__,)
    store.store_array("probe", key, sources, np.zeros(2))
    (path,) = folder.iterdir()
    buffer = io.BytesIO()
    np.save(buffer, np.array([{"x": 1}], dtype=object), allow_pickle=True)
    path.write_bytes(buffer.getvalue())
    assert store.load_array("probe", key, sources) is None


def test_off_stores_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("BPFPS_CACHE_DIR", "off")
    assert store.folder() is None
    store.store_array("probe", b"k", (__file__,), np.zeros(3))
    assert store.load_array("probe", b"k", (__file__,)) is None


def test_an_inscribed_capsule_is_read_back_equal_and_a_planted_one_is_refused(folder):
    from bpfps.collision import bounds

    rng = np.random.default_rng(3)
    points = rng.normal(size=(40, 3)) * [0.05, 0.04, 0.2]
    key = b"\x01" * 16
    computed = bounds._inscribed_capsule(points)
    first = bounds._stored_capsule(key, points)  # computed and stored
    again = bounds._stored_capsule(key, points)  # read back
    for value in (first, again):
        assert value[0] == computed[0] and value[1] == computed[1]
        assert np.array_equal(value[2], computed[2].homogeneous)
    # a value outside the points' box (a planted or stale file): computed again
    (path,) = folder.glob("inscribed-capsule-*")
    planted = np.load(path)
    planted[2 + 3] = 5.0  # the capsule's centre 5 m away
    np.save(path, planted)
    redone = bounds._stored_capsule(key, points)
    assert np.array_equal(redone[2], computed[2].homogeneous)


def test_a_new_process_reads_the_range_cull_and_capsules_instead_of_computing(folder):
    """The mesh Panda's first checker, twice in fresh processes: the second evaluates no
    range-cull grid and no convex hull, and ends with the same pairs."""
    code = (
        "import json, sys\n"
        "import bpfps.collision.pairs as pairs, bpfps.collision.bounds as bounds\n"
        "from bpfps.scenario import load_scenario\n"
        "calls = {'cull': 0, 'hull': 0}\n"
        "cull, hull = pairs.range_cull, bounds._inscribed_capsule\n"
        "def counted_cull(*a, **k):\n    calls['cull'] += 1; return cull(*a, **k)\n"
        "def counted_hull(*a, **k):\n    calls['hull'] += 1; return hull(*a, **k)\n"
        "pairs.range_cull, bounds._inscribed_capsule = counted_cull, counted_hull\n"
        "sc = load_scenario('panda-shelf'); start, goal, fixed = sc.endpoints(sc.group, None)\n"
        "ck = sc.scene.checker(sc.group, fixed=fixed)\n"
        "ok = bool(ck.is_valid(start))\n"
        "print(json.dumps({**calls, 'pairs': sorted(map(list, ck.pairs.names)), 'ok': ok}))\n"
    )
    env = {**os.environ, "BPFPS_CACHE_DIR": str(folder)}

    def run():
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
        )
        return json.loads(out.stdout.strip().splitlines()[-1])

    first, second = run(), run()
    assert first["cull"] >= 1 and first["hull"] >= 1  # computed the first time
    assert second["cull"] == 0 and second["hull"] == 0  # read the second
    assert second["pairs"] == first["pairs"] and second["ok"] == first["ok"]
