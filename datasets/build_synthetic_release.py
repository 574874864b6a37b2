"""The script that made the shipped synthetic benchmark (:mod:`datasets.synthetic_release`).

Write a new release (never over an existing file)::

    python -m datasets.build_synthetic_release datasets/data/synthetic-v2.npz

Check that this machine's generator still makes the shipped file (exact integers, floats
to :data:`~datasets.synthetic_release.REGENERATION_TOLERANCE`)::

    python -m datasets.build_synthetic_release --check
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from datasets.synthetic import MODELS_PER_CLASS, SYNTHETIC_CLASSES, generate_model
from datasets.synthetic_release import (
    REGENERATION_TOLERANCE,
    RELEASE_PARTICIPANTS,
    RELEASE_PATH,
    RELEASE_SEED,
    ReleasedModel,
    read_release,
    write_release,
)


def regenerate() -> dict[str, ReleasedModel]:
    """Generate the release's models on this machine, by model id."""
    models = {}
    for class_name in SYNTHETIC_CLASSES:
        for index in range(MODELS_PER_CLASS):
            made = generate_model(RELEASE_SEED, class_name, index, RELEASE_PARTICIPANTS)
            models[f"{class_name}_{index + 1}"] = ReleasedModel(
                made.shape.vertices, made.shape.faces, made.shape.salient, made.ground_truth,
                made.participants)
    return models


def release_differences(shipped: Mapping[str, ReleasedModel],
                        made: Mapping[str, ReleasedModel]) -> list[str]:
    """What differs between two releases beyond :data:`REGENERATION_TOLERANCE` (empty: none)."""
    if list(shipped) != list(made):
        return [f"model ids differ: {list(shipped)} != {list(made)}"]
    problems = []
    for model_id, ours in shipped.items():
        theirs = made[model_id]
        for name in ("faces", "salient"):
            if not np.array_equal(getattr(ours, name), getattr(theirs, name)):
                problems.append(f"{model_id}: {name} differ")
        if len(ours.participants) != len(theirs.participants) or not all(
                np.array_equal(a, b) for a, b in zip(ours.participants, theirs.participants,
                                                     strict=True)):
            problems.append(f"{model_id}: participants' selections differ")
        for name in ("vertices", "ground_truth"):
            a, b = getattr(ours, name), getattr(theirs, name)
            if a.shape != b.shape:
                problems.append(f"{model_id}: {name} shape {a.shape} != {b.shape}")
            elif (gap := float(np.abs(a - b).max(initial=0.0))) > REGENERATION_TOLERANCE:
                problems.append(f"{model_id}: {name} differ by up to {gap:.3g}")
    return problems


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m datasets.build_synthetic_release",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("output", nargs="?", type=Path,
                        help="write a new release file here (never over an existing one)")
    parser.add_argument("--check", action="store_true",
                        help="regenerate on this machine and compare with the shipped file")
    args = parser.parse_args(argv)
    if args.check:
        problems = release_differences(read_release(), regenerate())
        print("\n".join(problems) or f"{RELEASE_PATH.name}: regenerated within "
                                      f"{REGENERATION_TOLERANCE:g}")
        return 1 if problems else 0
    if args.output is None:
        parser.error("give an output path or --check")
    if args.output.exists():
        parser.error(f"{args.output}: exists; a release is never replaced, bump its version")
    write_release(args.output, regenerate())
    print(f"{args.output}: {args.output.stat().st_size / 2**20:.2f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
