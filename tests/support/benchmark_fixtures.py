"""Small datasets and instrumented methods for the runner and report tests."""

from __future__ import annotations

from numbers import Real
from typing import ClassVar

import numpy as np
import pytest

from datasets.model import Dataset, Model
from saliency import registry
from saliency.base import SaliencyMethod, minmax
from saliency.geometry import ShapeGeometry
from saliency.geometry import _shape as shape_module
from saliency.params import Interval, ParameterConstraints
from tests.support.shapes import fibonacci_sphere


class TinyDataset(Dataset):
    """``n`` noisy spheres in two classes; ground truth peaks at the north pole.

    Every model has ``n_participants`` participants who select vertices near
    the pole (a per-model random subset), so AUC/NSS/LCC of a map that
    follows ``z`` are high and those of a random map are near chance.
    """

    def __init__(self, n: int = 4, n_points: int = 150, seed: int = 0, name: str = "tiny",
                 n_participants: int = 3, with_participants: bool = True):
        self.name = name
        self.classes = ["alpha", "beta"]
        self.ids = [f"m{i}" for i in range(n)]
        self.n_points = n_points
        self.seed = seed
        self.n_participants = n_participants
        self.with_participants = with_participants

    @property
    def has_ground_truth(self) -> bool:
        return True

    def load(self, model_id: str) -> Model:
        index = self.ids.index(model_id)
        rng = np.random.default_rng([self.seed, index])
        vertices = fibonacci_sphere(self.n_points + 10 * index)
        vertices = vertices + rng.normal(scale=0.01, size=vertices.shape)
        ground_truth = np.exp(-4 * np.linalg.norm(vertices - [0, 0, 1], axis=1))
        near_pole = np.flatnonzero(vertices[:, 2] > 0.8)
        participants = None
        if self.with_participants:
            participants = [
                rng.choice(near_pole, size=min(3, len(near_pole)), replace=False)
                for _ in range(self.n_participants)
            ]
        return Model(
            id=model_id,
            class_name=self.classes[index % 2],
            vertices=vertices,
            ground_truth=ground_truth,
            participants=participants,
        )


class HeightSaliency(SaliencyMethod):
    """Saliency = (height ``z`` + ``offset``) ** ``power`` (min–max), counting its calls."""

    name = "height"
    calls: ClassVar[list[int]] = []
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "power": [Interval(Real, None, None)], "offset": [Interval(Real, None, None)],
    }

    def __init__(self, power: float = 1.0, offset: float = 1.0):
        self.power = power
        self.offset = offset

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        HeightSaliency.calls.append(shape.n_points)
        return minmax((shape.points[:, 2] + self.offset) ** self.power)


class BrokenSaliency(SaliencyMethod):
    """Always raises: the runner must record the failure and go on."""

    name = "broken"

    def __init__(self) -> None:
        pass

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        raise RuntimeError("deliberate failure")


class InterruptingSaliency(SaliencyMethod):
    """Raises KeyboardInterrupt on clouds with more than ``interrupt_above`` points.

    ``interrupt_above`` is a class attribute (not a parameter) so that the
    spec and the cache key stay the same when the test "fixes" the problem.
    """

    name = "interrupting"
    interrupt_above: ClassVar[int | None] = None

    def __init__(self) -> None:
        pass

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        if self.interrupt_above is not None and shape.n_points > self.interrupt_above:
            raise KeyboardInterrupt
        return minmax(shape.points[:, 0])


@pytest.fixture
def instrumented_methods(monkeypatch):
    """Register the instrumented methods for one test."""
    for cls in (HeightSaliency, BrokenSaliency, InterruptingSaliency):
        monkeypatch.setitem(registry.METHODS, cls.name, cls)
    HeightSaliency.calls.clear()
    monkeypatch.setattr(InterruptingSaliency, "interrupt_above", None)
    return HeightSaliency


def counting(monkeypatch, name: str) -> list[tuple]:
    """Record the calls of the kernel ``name`` that ShapeGeometry makes (and still make them)."""
    calls: list[tuple] = []
    original = getattr(shape_module, name)

    def wrapper(*args, **kwargs):
        calls.append(args[1:])
        return original(*args, **kwargs)

    monkeypatch.setattr(shape_module, name, wrapper)
    return calls
