"""Named planning problems: they load from anywhere; bad files fail with file, key and reason."""

import json
import math
import re
from pathlib import Path

import pytest

import snakeplan as sp
from snakeplan import problems
from snakeplan.planning import load_plan_problem

CONTRACT = {f"vis-{f}-{d}" for f in ("kinematic", "dynamic", "kinodynamic") for d in ("x", "y", "theta")} | {
    "snakeboard-forward", "snakeboard-turn", "vis-parallel-park", "custom-unequal-snake-x"}

GOOD = '''schema = "snakeplan.problem/1"
description = "test"
[system]
name = "variable_inertia_snakeboard"
params = { m = 1.0 }
[gait]
family = "dynamic"
period = 6.0
[objective]
maximize = "y"
[limits]
alpha = [-1.0, 1.0]
alpha_dot = [-2.0, 2.0]
'''


def test_the_named_problems_of_the_contract_load_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert CONTRACT <= set(problems.names())
    for name in problems.names():
        p = load_plan_problem(name).base if problems.is_plan(name) else sp.load_problem(name)
        assert p.name == name and p.description
    p = sp.load_problem("vis-kinodynamic-y")
    assert (p.family, p.objective.maximize, p.system, p.params["L"]) == ("kinodynamic", "y",
                                                                         "variable_inertia_snakeboard", 0.5)
    park = sp.load_problem("vis-parallel-park")
    assert park.objective.target == (0.0, 0.3, 0.0) and park.objective.maximize is None


def test_the_key_tables_of_problems_readme_are_generated_from_the_declaration():
    """problems/README.md holds the two key tables exactly as schema.keys.markdown_table
    writes them from DECLARATION, the one declaration of the file's keys (regenerate them
    with ``python -c "from snakeplan.schema.keys import markdown_table as t; print(t(exclude='goal'));
    print(t(table='goal'))"``), and the loader's tables name exactly the declared keys."""
    from snakeplan.schema.keys import DECLARATION, TYPES, markdown_table

    readme = (Path(problems.__file__).parents[2] / "problems" / "README.md").read_text()
    assert markdown_table(exclude="goal") in readme
    assert markdown_table(table="goal") in readme
    documented = re.findall(r"^\| `\[(\w+)\] (\w+)` \|", readme, flags=re.M)
    assert sorted(f"{t}.{k}" for t, k in documented) == sorted(k.name for k in DECLARATION if "." in k.name)
    assert set(TYPES) == {k.name for k in DECLARATION}


def _documented(text):
    """A default as the table writes it, as a value (None where it is words)."""
    if text in ("true", "false"):
        return text == "true"
    if text == "none":
        return None
    if text == "2 pi":
        return 2 * math.pi
    if re.fullmatch(r"`\"[^\"]*\"`", text):
        return text[2:-2]
    try:
        return json.loads(text)
    except ValueError:
        return None


def test_the_documented_defaults_are_the_dataclasses_defaults():
    """Every default the key table states as a value is the value a Problem (with its
    Objective and Limits) takes by default."""
    from snakeplan.schema.keys import DECLARATION

    p = sp.Problem()
    owner = {"gait": p, "transcription": p, "solver": p, "objective": p.objective, "limits": p.limits}
    checked = 0
    for key in DECLARATION:
        head, _, leaf = key.name.partition(".")
        value = _documented(key.default)
        obj = owner.get(head)
        if obj is None or value is None or not hasattr(obj, leaf):
            continue
        actual = getattr(obj, leaf)
        actual = list(actual) if isinstance(actual, tuple) else actual
        assert actual == pytest.approx(value) if isinstance(value, (int, float)) else actual == value, key.name
        checked += 1
    assert checked >= 15


def test_a_problem_file_loads_from_a_path_and_round_trips(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(GOOD)
    p = sp.load_problem(path)
    assert (p.name, p.family, p.period, p.params["m"], p.params["R"]) == ("mine", "dynamic", 6.0, 1.0, 1.0)
    again = tmp_path / "again.toml"
    again.write_text(problems.problem_to_toml(p))
    assert sp.load_problem(again) == p


@pytest.mark.parametrize("edit,pattern", [
    (("[gait]", "[gait]\ncolour = 1"), r"bad.toml: unknown key 'gait.colour'; valid keys of \[gait\]: family, period"),
    (("description", "speed = 1\ndescription"), r"unknown key 'speed'; valid keys: schema, name"),
    (("period = 6.0", 'period = "long"'), r"bad.toml: key gait.period: must be a number, got 'long'"),
    (("period = 6.0", "period = -1.0"), r"bad.toml: key gait.period: must be finite and in \[0.001, 10000\] s, got -1.0"),
    (("m = 1.0", "m = -1.0"), r"bad.toml: key system.params.m: .*must be finite and > 0"),
    (("m = 1.0", "mass = 1.0"), r"bad.toml: key system.params.mass: unknown parameter 'mass'.*valid: m, R, L"),
    (("alpha = [-1.0, 1.0]", "alpha = [1.0, -1.0]"), r"bad.toml: key limits.alpha: must have low < high, got \[1.0, -1.0\]"),
    (("alpha = [-1.0, 1.0]", "alpha = [1.0]"), r"bad.toml: key limits.alpha: must be a pair"),
    (('name = "variable_inertia_snakeboard"', 'name = "skateboard"'), r"key system.name: unknown system 'skateboard'"),
    (('family = "dynamic"', 'family = "geometric"'), r"key gait.family: unknown family 'geometric'; valid: kinematic"),
    (('schema = "snakeplan.problem/1"', 'schema = "snakeplan.problem/2"'), r"key schema: must be 'snakeplan.problem/1'"),
    (("[objective]", "[objective]\ntarget = [1.0, 0.0, 0.0]"), r"\[objective\]: an objective needs exactly one"),
    (("alpha_dot = [-2.0, 2.0]", "alpha_dot = [-2.0, 2.0"), r"bad.toml: not valid TOML"),
])
def test_malformed_files_name_file_key_and_reason(tmp_path, edit, pattern):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(*edit, 1))
    with pytest.raises(sp.InputError) as exc:
        sp.load_problem(path)
    assert re.search(pattern, str(exc.value)), str(exc.value)
    assert "\n" not in str(exc.value)


def test_unknown_problem_names_list_the_valid_ones():
    with pytest.raises(sp.InputError, match="unknown problem .vis-x.; valid: custom-unequal-snake-x, four-link-x, snakeboard-efficient-forward, snakeboard-forward"):
        sp.load_problem("vis-x")
    with pytest.raises(sp.InputError, match="no such problem file"):
        sp.load_problem("missing.toml")


def test_a_robot_defined_in_the_file_is_built_from_bodies_and_wheels():
    p = sp.load_problem("custom-unequal-snake-x")
    system = p.build_system()
    assert system.kind == "mixed (l - k = 1)" and system.has_full_model
    assert system.reduced.scaled  # wheels at the point masses: an integrating factor exists
    b = system.blocks_at([0.3, -0.2])
    # the centre-link inertia term is the sum of the tips' m |p|^2 + j
    import math
    L, R1, R2, a1, a2 = 0.4, 1.0, 0.8, 0.3, -0.2
    I33 = 1.5 * ((L + R1 * math.cos(a1)) ** 2 + (R1 * math.sin(a1)) ** 2) + 1.5 + \
        0.8 * ((L + R2 * math.cos(a2)) ** 2 + (R2 * math.sin(a2)) ** 2) + 0.512
    assert abs(b["I"][2, 2] - I33) <= 1e-12


@pytest.mark.parametrize("edit,pattern", [
    (('heading = "alpha1" }', 'heading = "alpha1", grip = 1 }'), r"bad.toml: key system.robot: unknown key system.robot.wheels\[0\].grip"),
    (('orientation = "alpha1"', 'orientation = "beta1"'), r"bad.toml: key system.robot: .*unknown name 'beta1'"),
    (("mass = 1.5", "mass = -1.5"), r"bad.toml: key system.robot: system.robot.bodies\[0\].mass must be a number >= 0"),
])
def test_malformed_robot_tables_name_file_key_and_reason(tmp_path, edit, pattern):
    text = (Path(problems.__file__).parents[2] / "problems" / "custom-unequal-snake-x.toml").read_text()
    assert edit[0] in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(*edit, 1))
    with pytest.raises(sp.InputError) as exc:
        sp.load_problem(path)
    assert re.search(pattern, str(exc.value)), str(exc.value)
