"""A dataset whose models are made from another dataset's models (rotated, scanned, ...).

:class:`DerivedDataset` holds what every such wrapper shares: attributes it
does not define are looked up on the base dataset, the dataset-level facts
(ground truth present, human baseline possible, published scores applicable)
are the base's, and the checksum hashes the base's checksum with a
description of the derivation, so that runs and caches tell derived
datasets apart.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import Any

from datasets.model import Dataset, Model


class DerivedDataset(Dataset):
    """Models of ``base`` passed through :meth:`derive`.

    Subclasses implement :meth:`derive` and :meth:`derivation` (a string that
    identifies the derivation completely: it goes into the checksum), and may
    override ``ids`` and :meth:`load` when one base model gives several
    derived models.
    """

    def __init__(self, base: Dataset) -> None:
        self.base = base
        self.name = base.name
        self.classes: Sequence[str] = base.classes

    @property
    def ids(self) -> Sequence[str]:  # type: ignore[override]
        return self.base.ids

    def __getattr__(self, attribute: str) -> Any:
        if attribute == "base":  # not yet set (e.g. during unpickling)
            raise AttributeError(attribute)
        return getattr(self.base, attribute)

    def derive(self, model: Model) -> Model:  # pragma: no cover - abstract
        raise NotImplementedError

    def derivation(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def load(self, model_id: str) -> Model:
        return self.derive(self.base.load(model_id))

    def class_of(self, model_id: str) -> str:
        return self.base.class_of(model_id)

    @property
    def has_ground_truth(self) -> bool:
        return self.base.has_ground_truth

    @property
    def no_human_baseline(self) -> str | None:
        return getattr(self.base, "no_human_baseline", None)

    @property
    def derived_positives(self) -> str | None:
        return getattr(self.base, "derived_positives", None)

    @property
    def published_not_applicable(self) -> str | None:
        return getattr(self.base, "published_not_applicable", None)

    @property
    def split_leakage(self) -> str | None:
        return getattr(self.base, "split_leakage", None)

    def checksum(self) -> str:
        """Hash of the base dataset's checksum and :meth:`derivation`."""
        digest = hashlib.sha256(f"{self.base.checksum()}|{self.derivation()}".encode())
        return digest.hexdigest()[:16]

    def describe(self) -> str:
        return f"{self.base.describe()}\nderived: {self.derivation()}"
