"""The options the run-type commands share: every dataset kind is named in their help."""

from __future__ import annotations

import pytest

from benchmarks.cli import build_parser
from datasets.registry import DATASET_KINDS


@pytest.mark.parametrize("command", ["run", "sweep", "reproduce", "robustness"])
def test_dataset_help_names_every_dataset_kind(command, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    dataset_help = text.split("--dataset SPEC", 2)[-1]
    for kind in DATASET_KINDS:
        assert kind in dataset_help, f"{command} --dataset help omits {kind!r}"
