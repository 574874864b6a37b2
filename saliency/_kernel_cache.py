"""Where numba keeps the compiled kernels of this package (``cache=True``), one folder per code.

Numba's own cache checks only the source file of each kernel: a kernel that
calls a helper from another file (``_small_linalg.cholesky_solve`` inside the
normals, the quadric fits, the lasso) keeps its stale machine code when only
the helper changes. And its default place, ``__pycache__`` beside the
sources, may not be writable (a system-wide ``pip install``).

So, on ``import saliency``, :func:`configure` points numba at
``ROOT/<code>``: ``ROOT`` is ``$NUMBA_CACHE_DIR`` when set, else
``$XDG_CACHE_HOME/pcsal/numba`` (``~/.cache/pcsal/numba``), and ``<code>`` a
hash of every source file of the package **[choice]**: any edit of
``saliency/`` gets a new folder and recompiles every kernel, the same rule
that already drops the cached maps (:func:`benchmarks.runs.cache.code_version`),
which cost more to recompute than the kernels. Folders of other code are
removed, keeping the :data:`KEEP` most recently used (another checkout, a
branch switched back to).
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

#: code folders kept under the root, the current one included **[choice]**: about 4 MB each,
#: and enough for several checkouts or branches on one machine not to evict each other
KEEP = 16


def sources_hash(package: Path, pattern: str = "*.py") -> str:
    """Short SHA-256 (12 hex digits) of the relative paths and bytes of every file matching
    ``pattern`` under ``package`` (``__pycache__`` aside): with ``*.py``,
    :func:`benchmarks.runs.cache.code_version` of it."""
    digest = hashlib.sha256()
    for source in sorted(package.rglob(pattern)):
        if source.is_file() and "__pycache__" not in source.parts:
            digest.update(source.relative_to(package).as_posix().encode())
            digest.update(source.read_bytes())
    return digest.hexdigest()[:12]


def cache_root() -> Path:
    """``$NUMBA_CACHE_DIR``, else ``$XDG_CACHE_HOME/pcsal/numba``, else ``~/.cache/pcsal/numba``
    (an empty variable counts as unset)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]).expanduser()
    user = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(user).expanduser() / "pcsal" / "numba"


def _prune(root: Path, current: Path) -> None:
    """Remove code folders under ``root`` beyond the :data:`KEEP` most recently used."""
    others = [p for p in root.iterdir() if p.is_dir() and p != current]
    others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    for stale in others[KEEP - 1:]:
        shutil.rmtree(stale, ignore_errors=True)


def configure(package: Path = Path(__file__).parent) -> Path | None:
    """Point numba's kernel cache at ``cache_root()/<sources_hash(package)>``; return it.

    Must run before the package's kernels are defined (numba picks the folder
    of a ``cache=True`` kernel when it decorates it): ``saliency/__init__.py``
    calls it first. A folder that cannot be created leaves numba's own
    default (``__pycache__``, or no cache) in place, and returns None.
    """
    from numba.core import config

    folder = cache_root() / sources_hash(package)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # most recently used, for the pruning
        _prune(folder.parent, folder)
    except OSError:
        return None
    config.CACHE_DIR = str(folder)
    return folder
