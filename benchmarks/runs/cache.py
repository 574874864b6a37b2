"""Content-addressed cache of saliency maps on disk.

A map is stored under the SHA-256 of (method name, all its parameters, the
model's content hash, a hash of the sources of the method's package). A
rerun, or a run that only changes the metrics, finds every map and
recomputes nothing; editing any file of ``saliency/`` invalidates the maps.
Files are written atomically, so concurrent workers and interrupted runs
never leave a corrupt entry.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from datasets.io import atomic_write
from datasets.io.storage import cache_home
from saliency._kernel_cache import sources_hash


def code_version(obj: object) -> str:
    """Short hash of the sources of the package defining ``obj`` (e.g. all of ``saliency/``).

    ``obj`` is a class or function (a method class, ``metrics.human_one_vs_all``).
    Any edit of a method or of the shared code it uses (geometry, FPFH, ...)
    changes it, so cached maps never outlive the code that made them; edits
    elsewhere (metrics, datasets, reports) leave it unchanged. For
    ``saliency/`` it also names the folder of the compiled numba kernels
    (:mod:`saliency._kernel_cache`).
    """
    module = inspect.getmodule(obj)
    path = getattr(module, "__file__", None)
    if path is None:
        return "unknown"
    package = sys.modules.get(module.__name__.split(".")[0])
    return sources_hash(Path(getattr(package, "__file__", None) or path).parent)


def cache_key(method: str, params: dict[str, Any], model_hash: str, code: str = "") -> str:
    """Hex SHA-256 identifying one map.

    Parameters
    ----------
    method : str
        Registry name.
    params : dict
        Every parameter of the method (defaults included), JSON-serialisable
        or converted with ``str``.
    model_hash : str
        :meth:`datasets.model.Model.content_hash` of the model.
    code : str
        :func:`code_version` of the method's class.

    The same key serves cached scores (:meth:`MapCache.get_scores`): then
    ``method`` is ``"hs"`` and ``model_hash`` covers the mesh and the
    participants.
    """
    payload = json.dumps(
        {"method": method, "params": params, "model": model_hash, "code": code},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(payload.encode()).hexdigest()


@dataclass(frozen=True)
class CachedScores:
    """Cached metric values (name -> value) and the seconds they took."""

    values: dict[str, float]
    seconds: float


@dataclass(frozen=True)
class CachedMap:
    """A cached per-point map and the seconds it took to compute."""

    values: np.ndarray
    seconds: float


class MapCache:
    """Saliency maps (and HS scores) on disk, ``<root>/<key[:2]>/<key>.npz``.

    Parameters
    ----------
    root : path-like, optional
        Folder; :func:`datasets.io.storage.cache_home` when omitted.
    enabled : bool
        ``False`` makes every lookup miss and every store a no-op.
    """

    def __init__(self, root: str | os.PathLike | None = None, enabled: bool = True):
        self.root = Path(root).expanduser() if root is not None else cache_home()
        self.enabled = enabled

    def path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.npz"

    def _load(self, key: str, build):
        """``build(npz)`` of the entry, or None on a miss; an unreadable entry is dropped."""
        if not self.enabled:
            return None
        path = self.path(key)
        if not path.exists():
            return None
        try:
            with np.load(path) as stored:
                return build(stored)
        except (OSError, ValueError, KeyError, EOFError):
            path.unlink(missing_ok=True)
            return None

    def get(self, key: str) -> CachedMap | None:
        """The cached map, or None on a miss (or an unreadable entry, which is dropped)."""
        return self._load(
            key,
            lambda stored: CachedMap(stored["values"].astype(np.float64), float(stored["seconds"])),
        )

    def put(self, key: str, values: np.ndarray, seconds: float) -> None:
        """Store a map atomically (float64, exactly as computed)."""
        if not self.enabled:
            return
        with atomic_write(self.path(key), "wb") as handle:
            np.savez(handle, values=np.asarray(values, dtype=np.float64), seconds=seconds)

    def get_scores(self, key: str) -> CachedScores | None:
        """Cached scores (e.g. of HS, which has no single map), or None on a miss."""
        return self._load(
            key,
            lambda stored: CachedScores(
                dict(zip(stored["names"].tolist(), stored["values"].tolist(), strict=True)),
                float(stored["seconds"]),
            ),
        )

    def put_scores(self, key: str, scores: dict[str, float], seconds: float) -> None:
        """Store metric values atomically."""
        if not self.enabled:
            return
        names = np.array(list(scores), dtype=str)
        values = np.array([float(v) for v in scores.values()], dtype=np.float64)
        with atomic_write(self.path(key), "wb") as handle:
            np.savez(handle, names=names, values=values, seconds=seconds)
