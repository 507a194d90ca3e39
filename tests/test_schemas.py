"""The published JSON Schemas describe the files bpfps reads and writes: every shipped
scenario validates against the scenario schema, a written plan.json against the plan
schema, and a file the schema refuses is one bpfps refuses too."""

from __future__ import annotations

import json
import tomllib
from importlib import resources

import jsonschema
import pytest

from bpfps import errors
from bpfps.cli import main
from bpfps.dualarm.io import load_plan, plan_schema
from bpfps.scenario import load_scenario, shipped_scenarios


def _scenario_schema() -> dict:
    return json.loads((resources.files("bpfps") / "scenario.schema.json").read_text())


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_validates_against_the_scenario_schema(name):
    path = resources.files("bpfps") / "scenarios" / f"{name}.toml"
    jsonschema.validate(tomllib.loads(path.read_text()), _scenario_schema())


def test_a_scenario_the_schema_refuses_bpfps_refuses(tmp_path):
    body = (
        'name = "x"\n[[obstacles]]\nname = "s"\nsphere = { centre = [1e300, 0, 0], radius = 1 }\n'
    )
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(tomllib.loads(body), _scenario_schema())
    path = tmp_path / "s.toml"
    path.write_text(body)
    with pytest.raises(errors.BpfpsError):
        load_scenario(path)


def test_a_written_plan_validates_against_the_plan_schema(tmp_path):
    assert main(["plan", "paper-table5", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "plan.json").read_text())
    jsonschema.validate(data, plan_schema())
    data["version"] = 3  # a newer version than this bpfps reads
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, plan_schema())
    (tmp_path / "plan.json").write_text(json.dumps(data))
    with pytest.raises(errors.ModelFileError, match="version"):
        load_plan(tmp_path / "plan.json")
