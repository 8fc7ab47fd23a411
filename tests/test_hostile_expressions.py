"""Hostile expressions, robot tables and parameters: always one InputError line, never a
traceback, and the message names the bound or the cause.

The property-based test renders random expression trees (numbers from zero to beyond the
float range, known and unknown names, every binary operator Python has, calls with any
arity, attributes, subscripts, lambdas, strings, deep and long chains) and checks that
:func:`parse_expression` and :func:`constant` raise nothing but an InputError; when the
text is made of numbers only and is accepted, the value is Python's own.
"""

import copy
import math
import re
from pathlib import Path

import casadi as ca
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan import cli, problems
from snakeplan.bounds import (
    MAX_EXPRESSION_CHARS,
    MAX_EXPRESSION_DEPTH,
    MAX_EXPRESSION_NODES,
)
from snakeplan.errors import InputError
from snakeplan.expressions import FUNCTIONS, constant, parse_expression
from snakeplan.systems import MAX_PARAMETER
from snakeplan.systems.custom import MAX_ROBOT_ITEMS, robot_from_data

T = ca.SX.sym("t")
#: An accepted message is one line; its length is bounded (long texts are cut).
MAX_MESSAGE = 600


def refused(call, *args) -> str:
    """The message of the InputError ``call(*args)`` raises, checked to be one short line."""
    with pytest.raises(InputError) as exc:
        call(*args)
    message = str(exc.value)
    assert "\n" not in message and len(message) <= MAX_MESSAGE, message
    return message


# -- random expression trees ------------------------------------------------------------------
# A tree is rendered as (text, reference): the reference is the same text with every number
# written as a float (None when a number has no float), for Python's own evaluation.

def _number(n):
    try:
        return str(n), repr(float(n))
    except OverflowError:  # an int beyond the float range
        return str(n), None


NUMBERS = st.one_of(
    st.integers(0, 12),
    st.sampled_from([0, 1, 2, 9, 10, 400, 10**20, 10**400, 2**1100]),
    st.floats(0.0, 1e308, allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, 0.5, 5e-324, 1e-300, 1e300, 1.7976931348623157e308]),
).map(_number)
NAMES = st.sampled_from(["t", "pi", "e", "x", "alpha1", "open", "__import__", "sin"]).map(lambda s: (s, s))
JUNK = st.sampled_from(["'abc'", "b'x'", "None", "True", "1j", "...", "[1, 2]", "{}", "0x" + "f" * 300,
                        "'" + "s" * 200 + "'", "1e400"]).map(lambda s: (s, None if s in ("0x" + "f" * 300, "1e400") else s))
LEAVES = st.one_of(NUMBERS, NAMES, JUNK)
BINARY = ["+", "-", "*", "/", "**", "^", "//", "%", "@", "<<", ">>", "&", "|", "<", "==", "and", "or"]
CALLEES = sorted(FUNCTIONS) + ["foo", "eval", "__import__", "exec"]


def _join(template, *parts):
    """``template`` filled with the parts' texts, and with their references (None if any is)."""
    text = template.format(*(p[0] for p in parts))
    refs = [p[1] for p in parts]
    return text, None if any(r is None for r in refs) else template.format(*refs)


def _extend(children):
    binary = st.tuples(children, st.sampled_from(BINARY), children, st.booleans()).map(
        lambda a: _join("({}" + f" {a[1]} " + "{})" if a[3] else "{}" + f" {a[1]} " + "{}", a[0], a[2]))
    unary = st.tuples(st.sampled_from(["-", "+", "~", "not "]), children).map(lambda a: _join(a[0] + "({})", a[1]))
    call = st.tuples(st.sampled_from(CALLEES), st.lists(children, min_size=0, max_size=3)).map(
        lambda a: _join(a[0] + "(" + ", ".join(["{}"] * len(a[1])) + ")", *a[1]))
    other = st.tuples(st.sampled_from([
        "({}).real", "({})[0]", "(lambda x: {})", "(lambda: {})()", "({}, 1)", "sin(x={})", "sin(*{})",
        "[x for x in ({},)]", "(x := {})", "({} if 1 else 2)", "{}.__class__",
    ]), children).map(lambda a: _join(a[0], a[1]))
    # up to 3000 links, but not many more characters than the bound (a long child, repeated)
    chain = st.tuples(children, st.sampled_from(["+", "-", "*", "/"]), st.integers(1, 3000)).map(
        lambda a: (a[0], a[1], min(a[2], 2 * MAX_EXPRESSION_CHARS // (len(a[0][0]) + 5) + 1))).map(
        lambda a: _join(f" {a[1]} ".join(["({})"] * a[2]), *[a[0]] * a[2]))
    deep = st.tuples(st.sampled_from(["-", "sin(", "("]), children, st.integers(1, 120)).map(
        lambda a: _join(a[0] * a[2] + "{}" + (")" * a[2] if a[0] != "-" else ""), a[1]))
    # arithmetic twice as often as the rest, so that many trees are accepted
    return st.one_of(binary, binary, unary, call, call, other, chain, deep)


TREES = st.recursive(st.one_of(NUMBERS, NUMBERS, NAMES, LEAVES), _extend, max_leaves=30)
REFERENCE_NAMESPACE = {"__builtins__": {}, "pi": math.pi, "e": math.e, "abs": abs,
                       **{f: getattr(math, f) for f in FUNCTIONS if f != "abs"}}


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(TREES)
def test_random_expressions_raise_only_input_errors_and_numbers_evaluate_as_python(tree):
    text, reference = tree
    for call in (lambda s: parse_expression(s, {"t": T}), constant):
        try:
            value = call(text)
        except InputError as exc:
            message = str(exc)
            assert "\n" not in message and len(message) <= MAX_MESSAGE, message
            continue
        if not isinstance(value, float):
            continue  # a symbolic expression in t
        # accepted numbers only: a finite float, and every number of the text had a float
        assert math.isfinite(value) and reference is not None, (text, value)
        expected = eval(reference.replace("^", "**"), REFERENCE_NAMESPACE)  # our own numbers only
        assert isinstance(expected, float) and math.isclose(value, expected, rel_tol=1e-12, abs_tol=1e-300), \
            (text, value, expected)


# -- the listed hostile cases -------------------------------------------------------------------
@pytest.mark.parametrize("text,cause", [
    ("9**9**9", "9**9**9 overflows a float"),
    ("9^9^9", "9**9**9 overflows a float"),
    ("10**400", "10**400 overflows a float"),
    ("1e308*10", "1e308*10 overflows a float"),
    ("1e400", "1e400 overflows a float"),
    ("1/0", "1/0 divides by zero"),
    ("1 + 2 + 3/0", "3/0 divides by zero"),
    ("t/(t - t)", "t/(t - t) divides by zero"),
    ("0^-1", "0**-1 raises zero to a negative power"),
    ("(-8)^0.5", "(-8)**0.5 is not a real number"),
    ("log(0)", "log(0) is not finite (-inf)"),
    ("sqrt(-1)", "sqrt(-1) is not finite (nan)"),
    ("log(t - t)", "log(t - t) is not finite (-inf)"),
    ("0x" + "f" * 300, "is too large for a float"),
    ("1" * 5000, "an integer literal is too large for a float"),
    ("+".join(["t"] * 15000), f"is longer than {MAX_EXPRESSION_CHARS} characters (snakeplan's bound"),
    ("-" * 50000 + "t", f"is longer than {MAX_EXPRESSION_CHARS} characters (snakeplan's bound"),
    ("-" * 9000 + "t", f"nested deeper than {MAX_EXPRESSION_DEPTH} levels"),
    ("-" * (MAX_EXPRESSION_DEPTH + 1) + "t", f"nested deeper than {MAX_EXPRESSION_DEPTH} levels (snakeplan's bound"),
    ("sin(" * MAX_EXPRESSION_DEPTH + "t" + ")" * MAX_EXPRESSION_DEPTH, f"nested deeper than {MAX_EXPRESSION_DEPTH}"),
    ("+".join(["t"] * 2600), f"more than {MAX_EXPRESSION_NODES} nodes"),
    ("+".join(["t"] * 4500), f"{MAX_EXPRESSION_NODES} nodes"),
])
def test_hostile_expressions_are_one_line_input_errors_naming_the_cause(text, cause):
    for call, what in ((lambda s: parse_expression(s, {"t": T}), "expression"), (constant, "number")):
        message = refused(call, text)
        assert message.startswith(what + " '") and cause in message, message


def test_a_long_text_is_cut_in_the_message_and_its_length_given():
    text = "+".join(["t"] * 15000)
    message = refused(parse_expression, text, {"t": T})
    assert f"({len(text)} characters)" in message and text[:200] not in message


def test_long_flat_chains_are_one_level_deep_and_evaluate_without_recursion():
    total = parse_expression("+".join(["t"] * 2000), {"t": T})
    assert float(ca.substitute(total, T, 0.5)) == 1000.0
    product = "*".join(["2", "0.7"] * 1000)  # 5999 characters, 3999 nodes
    assert constant(product) == eval(product)  # a literal of ours
    # depth counts the literal too: 63 minus signs and the 1 are 64 levels, one more is refused
    assert constant("-" * (MAX_EXPRESSION_DEPTH - 1) + "1") == -1.0
    assert "nested deeper" in refused(constant, "-" * MAX_EXPRESSION_DEPTH + "1")


def test_paper_gaits_still_parse():
    gait = parse_expression("pi/4*(1 - sin(t) - 2*sin(t)^2)", {"t": T})
    assert abs(float(ca.substitute(gait, T, 0.3)) - math.pi / 4 * (1 - math.sin(0.3) - 2 * math.sin(0.3) ** 2)) <= 1e-15
    assert constant("pi/4") == math.pi / 4 and constant("-0.5") == -0.5
    assert "is not a constant" in refused(constant, "sin(t)")


def test_a_hostile_gait_flag_is_one_line_with_exit_code_2(capsys):
    code = cli.main(["evaluate", "--expr", "9**9**9", "--expr", "0"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "gait 'expression' component 1 '9**9**9': 9**9**9 overflows a float" in err


# -- robot tables -----------------------------------------------------------------------------
ROBOT_FILE = Path(problems.__file__).parents[2] / "problems" / "custom-unequal-snake-x.toml"


@pytest.mark.parametrize("edit,pattern", [
    (("R2 = 0.8 }", "R2 = 0.8, alpha1 = 0.1 }"),
     r"system.robot.params.alpha1 is named like system.robot.base\[0\] \(the parameter would replace"),
    (("R2 = 0.8 }", "R2 = 0.8, pi = 3.0 }"), r"system.robot.params.pi is the constant pi = 3.14159 of the expression"),
    (("R2 = 0.8 }", "R2 = 0.8, sin = 1.0 }"), r"system.robot.params.sin is a function of the expression language"),
    (("R2 = 0.8 }", "R2 = 0.8, t = 1.0 }"), r"system.robot.params.t is reserved for the time t"),
    (("R2 = 0.8 }", "R2 = 0.8, lambda = 1.0 }"), r"system.robot.params.lambda is not a name \(an ASCII identifier"),
    (('base = ["alpha1", "alpha2"]', 'base = ["pi", "alpha2"]'), r"system.robot.base\[0\] 'pi' is the constant pi"),
    (('base = ["alpha1", "alpha2"]', 'base = ["sin", "alpha2"]'), r"system.robot.base\[0\] 'sin' is a function"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha1", "alpha1"]'), r"system.robot.base\[1\] 'alpha1' is already system.robot.base\[0\]"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha1", "x"]'), r"system.robot.base\[1\] 'x' is a column of a motion's samples"),
    (('base = ["alpha1", "alpha2"]', 'base = ["t", "alpha2"]'), r"system.robot.base\[0\] 't' is reserved for the time t"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha1", "alpha1_dot"]'),
     r"system.robot.base\[1\] 'alpha1_dot' is the samples' column of a rate of system.robot.base\[0\] 'alpha1'"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha 1", "alpha2"]'), r"system.robot.base\[0\] 'alpha 1' is not a name"),
    (("L = 0.4,", "L = 1e300,"), r"system.robot.params.L = 1e\+300 is out of range \[-1e\+06, 1e\+06\]"),
    (("L = 0.4,", "L = nan,"), r"system.robot.params.L must be a finite number, got nan"),
    (("mass = 1.5", "mass = 1e300"), r"system.robot.bodies\[0\].mass must be a number >= 0 and <= 1e\+06, got 1e\+300"),
    (("inertia = 1.5", "inertia = inf"), r"system.robot.bodies\[0\].inertia must be a number >= 0 and <= 1e\+06, got inf"),
    (("start = [-0.4, 0.0], end = [0.4, 0.0]", "start = [-inf, 0.0], end = [0.4, 0.0]"),
     r"system.robot.links\[0\].start\[0\] must be a finite number, got -inf"),
    (('position = ["L + R1*cos(alpha1)"', 'position = ["9**9**9 + L + R1*cos(alpha1)"'), r"9\*\*9\*\*9 overflows a float"),
])
def test_hostile_robot_tables_are_refused_with_the_key_and_the_clash(tmp_path, edit, pattern):
    text = ROBOT_FILE.read_text()
    assert edit[0] in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(*edit, 1))
    message = refused(sp.load_problem, path)
    assert message.startswith(f"{path}: key system.robot: ") and re.search(pattern, message), message


@pytest.mark.parametrize("key", ["base", "bodies", "wheels", "links", "params"])
def test_robot_lists_are_bounded(key):
    import tomllib

    data = tomllib.loads(ROBOT_FILE.read_text())["system"]["robot"]
    data = copy.deepcopy(data)
    n = MAX_ROBOT_ITEMS + 1
    if key == "base":
        data["base"] = [f"a{i}" for i in range(n)]
    elif key == "params":
        data["params"] = {f"p{i}": 1.0 for i in range(n)}
    else:
        data[key] = (data[key] * n)[:n]
    message = refused(robot_from_data, "big", data, "big.toml")
    assert f"system.robot.{key} has {n} entries, more than {MAX_ROBOT_ITEMS} (snakeplan's bound on a robot)" in message


# -- built-in system parameters -----------------------------------------------------------------
def test_built_in_parameters_beyond_the_bound_name_the_parameter_and_the_range():
    message = refused(sp.systems.get, "variable_inertia_snakeboard", {"L": 1e300})
    assert message == "parameter L = 1e+300 of system 'variable_inertia_snakeboard' is out of range (0, 1e+06]"
    message = refused(sp.systems.get, "snakeboard", {"J": 10**400})
    assert message == "parameter J of system 'snakeboard' is out of range (0, 1e+06], got an integer of 1329 bits"
    assert "must be finite and > 0, got '1e400'" in refused(sp.systems.get, "free_three_link", {"R": "1e400"})
    assert sp.systems.get("variable_inertia_snakeboard", L=MAX_PARAMETER).params["L"] == MAX_PARAMETER


def test_a_huge_parameter_in_a_problem_file_or_a_flag_is_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('''schema = "snakeplan.problem/1"
[system]
name = "variable_inertia_snakeboard"
params = { L = 1e300 }
[gait]
family = "dynamic"
period = 6.0
[objective]
maximize = "x"
''')
    message = refused(sp.load_problem, path)
    assert message.startswith(f"{path}: key system.params"), message
    assert re.search(r"key system.params(\.L)?: parameter L = 1e\+300 .*out of range \(0, 1e\+06\]", message), message
    code = cli.main(["evaluate", "table1-dynamic-1", "--param", "L=1e300"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "parameter L = 1e+300" in err, err


# -- names are ASCII: Python reads identifiers in their NFKC form -----------------------------------
@pytest.mark.parametrize("edit,pattern", [
    (("L = 0.4,", 'L = 0.4, "Ｌ" = 9.0,'), (r"system.robot.params.'Ｌ' is not an ASCII name \(an expression would read "
                                          r"it as 'L'\); names must be ASCII identifiers")),
    (("L = 0.4,", '"Ｌ" = 0.4,'), r"system.robot.params.'Ｌ' is not an ASCII name"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha1", "ａlpha2"]'),
     r"system.robot.base\[1\] 'ａlpha2' is not an ASCII name \(an expression would read it as 'alpha2'\)"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha1", "β"]'), r"system.robot.base\[1\] 'β' is not an ASCII name; "),
    (('position = ["L + R1*cos(alpha1)"', 'position = ["Ｌ + R1*cos(alpha1)"'),
     (r"position 'Ｌ \+ R1\*cos\(alpha1\)': the name 'Ｌ' is not ASCII \(Python would read it as 'L'\); names must be "
     r"ASCII identifiers")),
    (('heading = "alpha1" }', 'heading = "alpha1 − 0.1" }'), r"the character '−' \(U\+2212\) at offset 7 is not ASCII"),
    (('name = "tip 1"', "name = 3"), r"system.robot.bodies\[0\].name must be a string, got 3"),
    (('base = ["alpha1", "alpha2"]', 'base = ["alpha1", "a' + "b" * 200 + '"]'), r"is longer than 100 characters"),
])
def test_non_ascii_names_cannot_shadow_through_unicode_normalisation(tmp_path, edit, pattern):
    text = ROBOT_FILE.read_text()
    assert edit[0] in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(*edit, 1), encoding="utf-8")
    message = refused(sp.load_problem, path)
    assert re.search(pattern, message), message


def test_expressions_are_ascii_and_the_callers_names_match_in_nfkc_form():
    L, M = ca.SX.sym("L"), ca.SX.sym("M")
    assert "the name 'Ｌ' is not ASCII (Python would read it as 'L')" in refused(parse_expression, "Ｌ + 1", {"L": L})
    assert "the name 'αβ' is not ASCII; names must be ASCII identifiers" in refused(parse_expression, "αβ", {"t": T})
    assert "'é' (U+00E9)" not in refused(constant, "1 − 2")  # the minus sign U+2212, not a name
    assert "the character '−' (U+2212) at offset 2 is not ASCII; an expression is ASCII text" in refused(constant, "1 − 2")
    # a caller's name is matched as Python reads the text: "Ｌ" is "L", and two names of one form clash
    assert ca.is_equal(parse_expression("L", {"Ｌ": L}), L)
    assert "the names 'L' and 'Ｌ' are the same name after Unicode normalisation (NFKC)" in \
        refused(parse_expression, "L", {"L": L, "Ｌ": M})


def test_shown_cuts_any_value_to_one_short_line():
    from snakeplan.errors import shown

    assert shown([math.nan] * 10**6).endswith("... (1000000 entries)") and len(shown([math.nan] * 10**6)) <= 100
    assert shown("x" * 10**6).endswith("... (1000000 characters)") and len(shown("x" * 10**6)) <= 110
    assert shown(10**5000) == "an integer of 16610 bits" and shown([1, 10**5000]) == "[1, an integer of 16610 bits]"
    assert shown({"a": "b\nc\x1b"}) == "{'a': 'b\\nc\\x1b'}" and shown(2.5) == "2.5" and shown("ok") == "'ok'"
    deep = []
    for _ in range(5000):
        deep = [deep]
    assert len(shown(deep)) <= 100 and "\n" not in shown(["\u2028"] * 3)
    assert len(shown(["y" * 50] * 10, limit=40)) <= 40 + len(" (10 entries)")
