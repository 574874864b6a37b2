"""Method spec strings: syntax, canonical labels, parameters and errors."""

from __future__ import annotations

import pytest

from benchmarks.runs.specs import parse_spec, parse_spec_list, split_spec_list
from tests.support.benchmark_fixtures import instrumented_methods  # noqa: F401


def test_split_keeps_parameters_with_their_spec():
    assert split_spec_list("scs,scs:lam=0.5,fusion=sum,rs") == [
        "scs", "scs:lam=0.5,fusion=sum", "rs",
    ]
    assert split_spec_list("rs:seed=3,file:CS=/tmp/x, rs") == ["rs:seed=3", "file:CS=/tmp/x", "rs"]


def test_parameters_are_typed_and_the_label_is_canonical():
    spec = parse_spec("rs:seed=7")
    assert spec.kind == "method" and spec.params == {"seed": 7}
    assert isinstance(spec.params["seed"], int)
    assert spec.label == "rs:seed=7"
    assert parse_spec("rs").label == "rs"
    # a string parameter keeps its text, "none" included; others are typed
    spec = parse_spec("scs:scale=none,atom_norm=none,feature_scaling=rank,lam=0.5,k_min=30")
    assert spec.params == {"scale": "none", "atom_norm": "none", "feature_scaling": "rank",
                           "lam": 0.5, "k_min": 30}
    assert parse_spec(spec.label).params == spec.params


def test_resolved_params_fill_defaults_and_the_run_seed():
    assert parse_spec("rs").resolved_params() == {"seed": 0}
    assert parse_spec("rs").resolved_params(seed=5) == {"seed": 5}
    # a seed given in the spec wins over the run's
    assert parse_spec("rs:seed=2").resolved_params(seed=5) == {"seed": 2}


@pytest.mark.usefixtures("instrumented_methods")
def test_label_sorts_parameters_so_equal_specs_get_equal_labels():
    first, second = parse_spec_list("height:power=2,offset=0.5,height:offset=0.5")
    assert first.label == "height:offset=0.5,power=2"
    assert second.label == "height:offset=0.5"
    assert parse_spec("height:offset=0.5,power=2").label == first.label
    assert first.resolved_params() == {"power": 2, "offset": 0.5}


def test_file_and_human_specs(tmp_path):
    spec = parse_spec(f"file:CS={tmp_path}")
    assert (spec.kind, spec.name, spec.directory, spec.label) == ("file", "CS", tmp_path, "CS")
    assert spec.resolved_params() == {"dir": str(tmp_path)}
    human = parse_spec("hs")
    assert (human.kind, human.label) == ("human", "hs")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("nosuch", "unknown method 'nosuch'"),
        ("rs:colour=red", "unknown parameter"),
        ("rs:seed", "expected KEY=VALUE"),
        ("rs:seed=1,seed=2", "given twice"),
        ("file:CS", "expected file:LABEL=DIR"),
        ("hs:seed=1", "hs takes no parameters"),
        ("", "empty"),
    ],
)
def test_bad_specs_name_the_problem(text, message):
    with pytest.raises(ValueError, match=message):
        parse_spec(text)


def test_file_spec_needs_an_existing_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="is not a folder"):
        parse_spec(f"file:CS={tmp_path / 'absent'}")


def test_duplicate_and_empty_lists_are_rejected():
    with pytest.raises(ValueError, match="rs given more than once"):
        parse_spec_list("rs,rs")
    with pytest.raises(ValueError, match="no method given"):
        parse_spec_list(" , ")
    assert [s.label for s in parse_spec_list(["rs", "rs:seed=1"])] == ["rs", "rs:seed=1"]


def test_values_are_read_by_the_methods_constraints():
    """The one parser: booleans, None, options and lists by what the parameter is."""
    spec = parse_spec("lee:scales=[2,3.5],suppression=0")
    assert spec.params == {"scales": (2, 3.5), "suppression": False}
    assert spec.label == "lee:scales=[2,3.5],suppression=false"
    assert parse_spec(spec.label).params == spec.params
    assert [s.label for s in parse_spec_list("lee:scales=[2,3],rs")] == ["lee:scales=[2,3]", "rs"]
    assert parse_spec("ss:n_eigen=None").params == {"n_eigen": None}
    for text in ("lee:suppression=yes", "scs:lam=-1", "scs:k_min=2.5", "ss:laplacian=graph"):
        with pytest.raises(ValueError, match=r"method spec .*: method '\w+': parameter '\w+' must"):
            parse_spec(text)
