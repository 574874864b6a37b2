"""Where the optional real data (``../shared/data``, unpacked) lives."""

from __future__ import annotations

from pathlib import Path

from datasets.io.storage import shared_data_home


def shared_data_dir() -> Path | None:
    """Folder that ``../shared/data/unpack.sh`` unpacked into, or None."""
    folder = shared_data_home()
    if (folder / "shrec07-psb" / "Meshes").is_dir() and (folder / "tasse2016").is_dir():
        return folder
    return None
