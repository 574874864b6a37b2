"""Optional dependencies: the extras table matches pyproject, a missing one names its install."""

from __future__ import annotations

import tomllib

import pandas as pd
import pytest

from benchmarks.runs import requirements
from benchmarks.runs.requirements import EXTRAS, MissingDependencyError, require
from benchmarks.runs.run_folder import RESULT_COLUMNS, write_results
from benchmarks.runs.specs import parse_spec_list
from tests.support.paths import REPO


def test_every_extra_is_one_of_pyproject_and_installs_its_modules():
    declared = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    assert set(EXTRAS) <= set(declared)
    # the test extra installs every optional dependency: all modules are found here
    assert all(requirements.installed(m) for modules in EXTRAS.values() for m in modules)


def test_require_names_what_is_missing_and_how_to_install_it(monkeypatch):
    monkeypatch.setattr(requirements, "installed", lambda module: module != "distributed")
    with pytest.raises(MissingDependencyError) as caught:
        require("dask", "backend dask")
    assert str(caught.value) == ("backend dask needs distributed, which is not installed: "
                                 "pip install 'pcsal[dask]'")
    assert isinstance(caught.value, ImportError)
    require("emd", "metric emd")  # installed: no error


def test_specs_ask_for_an_extra_only_through_their_parameters(monkeypatch):
    monkeypatch.setattr(requirements, "installed", lambda module: False)
    requirements.require_for_specs(parse_spec_list("scs,rs,hs,scs:solver=lars"))
    with pytest.raises(MissingDependencyError, match="method scs:solver=spams"):
        requirements.require_for_specs(parse_spec_list("rs,scs:solver=spams"))


def test_results_parquet_is_skipped_without_pyarrow(tmp_path, monkeypatch):
    results = pd.DataFrame([dict.fromkeys(RESULT_COLUMNS, "x")])
    assert [p.name for p in write_results(tmp_path, results)] == ["results.csv",
                                                                  "results.parquet"]
    (tmp_path / "results.parquet").unlink()
    monkeypatch.setattr(requirements, "installed", lambda module: module != "pyarrow")
    assert [p.name for p in write_results(tmp_path, results)] == ["results.csv"]
    assert not (tmp_path / "results.parquet").exists()
