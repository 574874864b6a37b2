"""``saliency.params``: the constraints, the one parser of parameter text, and their errors."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
import pytest

from saliency.params import (
    Boolean,
    Interval,
    ListOf,
    Options,
    format_value,
    parse_params,
    parse_value,
    split_items,
    validate_params,
)

CONSTRAINTS = {
    "k": [Interval(Integral, 3, None, closed="left")],
    "lam": [Interval(Real, 0, 1, closed="right")],
    "mode": [Options(("none", "l2"))],
    "switch": [Boolean()],
    "n_eigen": [Interval(Integral, 2, None, closed="left"), None],
    "scales": [ListOf(Interval(Real, 0, None, closed="neither"))],
}


@pytest.mark.parametrize(
    ("name", "good", "bad"),
    [
        ("k", [3, np.int64(7), 10**400], [2, 3.0, True, "3", None]),
        ("lam", [1, 0.5, np.float64(1e-9)], [0, 0.0, 1.5, float("nan"), float("inf"), False]),
        ("mode", ["none", "l2"], ["L2", None, 2]),
        ("switch", [True, False, np.bool_(True)], [0, 1, "false", None]),
        ("n_eigen", [None, 2, 200], [1, 2.5, "none"]),
        ("scales", [(2, 3), [0.5], np.array([1.0, 2.0])], [(), (0, 1), 2, "2,3", [[1.0]]]),
    ],
)
def test_values_inside_and_outside_each_constraint(name, good, bad):
    for value in good:
        validate_params("m", CONSTRAINTS, {name: value})
    for value in bad:
        with pytest.raises(ValueError, match=rf"method 'm': parameter '{name}' must be"):
            validate_params("m", CONSTRAINTS, {name: value})


def test_the_message_says_what_is_allowed():
    with pytest.raises(ValueError, match=r"'lam' must be a number in \(0, 1\], got 1.5"):
        validate_params("m", CONSTRAINTS, {"lam": 1.5})
    with pytest.raises(ValueError, match=r"'n_eigen' must be an integer in \[2, inf\) or None"):
        validate_params("m", CONSTRAINTS, {"n_eigen": 1})
    with pytest.raises(ValueError, match=r"'mode' must be one of 'l2', 'none', got 'L2'"):
        validate_params("m", CONSTRAINTS, {"mode": "L2"})
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) colour for method 'm'; known: k"):
        validate_params("m", CONSTRAINTS, {"colour": 1})


@pytest.mark.parametrize(
    ("name", "text", "value"),
    [
        ("switch", "true", True), ("switch", "True", True), ("switch", "1", True),
        ("switch", "false", False), ("switch", "False", False), ("switch", "0", False),
        ("k", "30", 30), ("k", " 30 ", 30),
        ("lam", "0.5", 0.5), ("lam", "1", 1), ("lam", "1e-3", 1e-3),
        ("mode", "none", "none"),  # an option, not None
        ("n_eigen", "none", None), ("n_eigen", "None", None), ("n_eigen", "12", 12),
        ("scales", "[2,3.5]", (2, 3.5)), ("scales", "(2, 3)", (2, 3)), ("scales", "4", (4,)),
    ],
)
def test_text_is_read_by_the_constraints(name, text, value):
    parsed = parse_value("m", CONSTRAINTS, name, text)
    assert parsed == value and type(parsed) is type(value)


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("switch", "yes"), ("switch", "no"), ("switch", "TRUE"), ("switch", "2"), ("switch", ""),
        ("k", "3.0"), ("k", "2"), ("k", "three"),
        ("lam", "0"), ("lam", "nan"), ("lam", "x"),
        ("mode", "None"), ("n_eigen", "1"), ("scales", "[]"), ("scales", "[2,-1]"),
    ],
)
def test_text_no_constraint_reads_is_an_error(name, text):
    with pytest.raises(ValueError, match=rf"method 'm': parameter '{name}' must be .*got "):
        parse_value("m", CONSTRAINTS, name, text)


def test_parse_params_checks_names():
    assert parse_params("m", CONSTRAINTS, {"k": "4", "switch": "false"}) == {
        "k": 4, "switch": False}
    with pytest.raises(ValueError, match=r"unknown parameter.*colour"):
        parse_params("m", CONSTRAINTS, {"colour": "red"})


@pytest.mark.parametrize(
    "params",
    [{"k": 3}, {"lam": 0.1}, {"lam": 1}, {"mode": "none"}, {"switch": False},
     {"n_eigen": None}, {"scales": (2, 3, 4.5)}],
)
def test_format_value_round_trips_through_the_parser(params):
    ((name, value),) = params.items()
    assert parse_value("m", CONSTRAINTS, name, format_value(value)) == value


def test_split_items_keeps_brackets_together():
    assert split_items("a=[1,2],b=3") == ["a=[1,2]", "b=3"]
    assert split_items("x") == ["x"]
    assert split_items("(1,2),[3]") == ["(1,2)", "[3]"]
    for text in ("a=[1,2", "a=1]"):
        with pytest.raises(ValueError, match=r"bracket|unbalanced"):
            split_items(text)
