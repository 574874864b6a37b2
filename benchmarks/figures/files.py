"""Writing a matplotlib figure to disk: :func:`save_figure`, the one place every figure is saved."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")  # before pyplot is imported, by whichever module imports it first

if TYPE_CHECKING:
    from matplotlib.figure import Figure

from datasets.io import atomic_write

PIXEL_DPI = 100
"""Dots per inch of a figure whose size is given in pixels (pixels = inches x this)."""

IMAGE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg", ".gif", ".tif", ".tiff", ".bmp",
                  ".eps", ".webp")


def save_figure(figure: Figure, path: str | os.PathLike, *, formats: Sequence[str] = ("png",),
                dpi: float = PIXEL_DPI, tight: bool = False) -> list[Path]:
    """Write ``figure`` once per format, atomically and byte-for-byte reproducibly, and close it.

    Parameters
    ----------
    figure : matplotlib Figure
    path : path-like
        ``<stem>`` or ``<stem>.<format>``; each file is ``<stem>.<format>``.
    formats : sequence of str
        ``"png"`` and/or ``"svg"``.
    dpi : float
        Resolution; the default keeps a figure sized in pixels at that size.
    tight : bool
        Crop to the drawn content (``bbox_inches="tight"``), for plots.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.

    Raises
    ------
    ValueError
        ``path`` ends in an image suffix that is not one of ``formats``.

    Notes
    -----
    No date goes into the metadata and the SVG element ids come from a fixed
    salt, so the same figure gives the same bytes.
    """
    path = Path(path)
    suffixes = [f".{fmt.lower()}" for fmt in formats]
    if path.suffix.lower() in IMAGE_SUFFIXES and path.suffix.lower() not in suffixes:
        raise ValueError(f"{path}: figures are written as {', '.join(f.upper() for f in formats)}; "
                         f"give a path ending in {' or '.join(suffixes)}")
    paths = []
    for suffix in suffixes:
        target = path.with_suffix(suffix)
        metadata = {"Date": None} if suffix == ".svg" else {}
        with atomic_write(target, "wb") as handle, matplotlib.rc_context({"svg.hashsalt": "pcsal"}):
            figure.savefig(handle, format=suffix[1:], dpi=dpi, metadata=metadata,
                           facecolor=figure.get_facecolor(),
                           bbox_inches="tight" if tight else None)
        paths.append(target)
    pyplot = sys.modules.get("matplotlib.pyplot")  # a figure made by pyplot: pyplot is loaded
    if pyplot is not None:
        pyplot.close(figure)
    return paths
