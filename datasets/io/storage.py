"""File utilities: atomic writes, JSON, checksums, finding a data folder, data locations.

Every writer here is atomic (write to a temporary file in the same folder,
then rename), so an interrupted program never leaves a half-written output
behind.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from datasets.io.errors import InputError


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_writable(path: str | os.PathLike, what: str, *, folder: bool = True) -> Path:
    """Check, before any work, that an output can be written where it is asked for.

    Parameters
    ----------
    path : path-like
        The output: a folder (``folder=True``, created when missing) or a
        file (created or replaced, its folder created when missing).
    what : str
        What it is, the start of the message (``"--history"``).

    Returns
    -------
    Path

    Raises
    ------
    InputError
        ``path`` is a file where a folder is asked for (or the reverse), a
        file on the way is not a folder, or the nearest existing folder (or
        the existing file) is not writable.
    """
    path = Path(path)
    if path.exists() and path.is_dir() != folder:
        raise InputError(f"{what} {path}: is a {'file' if folder else 'folder'}, "
                         f"not a {'folder' if folder else 'file'}")
    if path.exists() and not folder and not os.access(path, os.W_OK):
        raise InputError(f"{what} {path}: the file is not writable")
    existing = path if folder else path.parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"{what} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{what} {path}: the folder {existing} is not writable")
    return path


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file next to ``path``; rename it onto ``path`` on success.

    Parameters
    ----------
    path : path-like
        Final destination. Its folder is created if missing.
    mode : {"w", "wb"}
        Text or binary mode.

    Yields
    ------
    file object
        Write to it; on an exception the temporary file is removed and
        ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp creates the file 0600; give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~_current_umask())
        with os.fdopen(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise



def write_json(path: str | os.PathLike, data: object, **dump_options: object) -> Path:
    """Write ``data`` as JSON (``json.dump`` options passed on) plus a newline, atomically."""
    path = Path(path)
    with atomic_write(path) as handle:
        json.dump(data, handle, **dump_options)
        handle.write("\n")
    return path



def child_folder(folder: Path, name: str) -> Path | None:
    """``folder``'s sub-folder called ``name`` in any letter case (exact first), or None."""
    if (folder / name).is_dir():
        return folder / name
    matches = sorted(sub for sub in folder.iterdir() if sub.is_dir()
                     and sub.name.lower() == name.lower()) if folder.is_dir() else []
    return matches[0] if matches else None


def find_folder_holding(folder: str | os.PathLike, marker: str, max_depth: int,
                        what: str, *, ignore_case: bool = False) -> Path:
    """The folder that holds the sub-folder ``marker``: ``folder`` or the only one below it.

    Looks in ``folder``, then its sub-folders, and so on down ``max_depth``
    levels, and takes the shallowest level holding one (archives often
    unpack into a folder of their own).

    Parameters
    ----------
    folder : path-like
    marker : str
        Name of the sub-folder that identifies the data (``Meshes``).
    max_depth : int
    what : str
        What ``folder`` should be, for messages (``"a SchellingData folder"``).
    ignore_case : bool
        Match ``marker`` in any letter case (:func:`child_folder`).

    Raises
    ------
    InputError
        ``folder`` missing, no candidate, or several on the shallowest level.
    """
    folder = Path(folder).expanduser()
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder (expected {what} with {marker}/)")
    level = [folder]
    for _ in range(max_depth + 1):
        found = [candidate for candidate in level if (
            child_folder(candidate, marker) if ignore_case else (candidate / marker).is_dir())]
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            names = ", ".join(candidate.relative_to(folder).as_posix() for candidate in found)
            raise InputError(
                f"{folder}: several folders hold {marker}/ ({names}); point at one of them"
            )
        level = sorted(
            sub for candidate in level for sub in candidate.iterdir()
            if sub.is_dir() and not sub.name.startswith(".")
        )  # fmt: skip
    raise InputError(f"{folder}: no {marker}/ folder here or up to {max_depth} level(s) down")



def checksum_files(label: str, paths: list[Path], root: Path) -> str:
    """SHA-256 (hex, 16 chars) of ``label`` and each file's path relative to ``root`` and bytes.

    What a dataset read from files uses as its checksum: it changes when
    any file changes, and costs one read of the bytes, no parsing.
    """
    digest = hashlib.sha256(label.encode())
    for path in sorted(paths):
        digest.update(Path(path).relative_to(root).as_posix().encode() + b"\0")
        with open(path, "rb") as handle:
            for block in iter(lambda handle=handle: handle.read(1 << 20), b""):
                digest.update(block)
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def _user_cache_root() -> Path:
    """``$XDG_CACHE_HOME`` when set and not empty, else ``~/.cache`` (the XDG rule)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache").expanduser()


def data_home() -> Path:
    """Where fetched datasets and built ground-truth maps live.

    ``$PCSAL_DATA_DIR`` if set, else ``$XDG_CACHE_HOME/pcsal``, else ``~/.cache/pcsal``
    (an empty variable counts as unset).
    """
    if os.environ.get("PCSAL_DATA_DIR"):
        return Path(os.environ["PCSAL_DATA_DIR"]).expanduser()
    return _user_cache_root() / "pcsal"


def cache_home() -> Path:
    """Where the runner's content-addressed maps live.

    ``$PCSAL_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/pcsal/maps``, else
    ``~/.cache/pcsal/maps`` (an empty variable counts as unset).
    """
    if os.environ.get("PCSAL_CACHE_DIR"):
        return Path(os.environ["PCSAL_CACHE_DIR"]).expanduser()
    return _user_cache_root() / "pcsal" / "maps"


def shared_data_home() -> Path:
    """Where ``../shared/data/unpack.sh`` unpacks the development data.

    ``$PCSAL_SHARED_DATA`` if set, else ``$XDG_CACHE_HOME/pcsal-shared``, else
    ``~/.cache/pcsal-shared`` (an empty variable counts as unset). Reports name
    the data of a run relative to this root (``$PCSAL_SHARED_DATA/...``).
    """
    if os.environ.get("PCSAL_SHARED_DATA"):
        return Path(os.environ["PCSAL_SHARED_DATA"]).expanduser()
    return _user_cache_root() / "pcsal-shared"


def portable_path_text(text: str) -> str:
    """``text`` with this machine's folders named as a reader can set them.

    The shared development data root becomes ``$PCSAL_SHARED_DATA``, the data
    home ``$PCSAL_DATA_DIR`` and the home folder ``~``, so a committed report
    names a dataset by a spec any reader can resolve
    (``landmarks:$PCSAL_SHARED_DATA/shrec07-landmarks-dev``).
    """
    roots = ((shared_data_home(), "$PCSAL_SHARED_DATA"), (data_home(), "$PCSAL_DATA_DIR"),
             (Path.home(), "~"))
    for root, name in roots:
        for form in {str(root), str(root.resolve())}:
            if form not in ("", "/", "."):
                text = text.replace(form.rstrip("/"), name)
    return text
