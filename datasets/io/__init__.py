"""Reading and writing the files the harness works with (four modules, as trimesh's ``exchange``).

* :mod:`datasets.io.errors`: :class:`InputError` and the file check every reader shares;
* :mod:`datasets.io.shapes`: point clouds and meshes (PLY, OFF, OBJ, XYZ/TXT, ``.npy``);
* :mod:`datasets.io.maps`: per-vertex maps (``.val``), selections (``.pid``),
  landmark tables (``.vts``), a coloured PLY for viewing a map;
* :mod:`datasets.io.storage`: file utilities (atomic writes, JSON, checksums,
  finding a data folder) and where pcsal keeps its data.

Every reader raises :class:`InputError` (a ``ValueError``) whose message
names the file and the problem; every writer is atomic.
"""

from datasets.io.errors import InputError
from datasets.io.maps import (
    line_of_row,
    read_pid,
    read_table,
    read_val,
    read_vts,
    write_colored_ply,
    write_pid,
    write_val,
)
from datasets.io.shapes import (
    MESH_FORMATS,
    POINT_FORMATS,
    PolygonMesh,
    fan_triangulate,
    read_points,
    read_polygon_mesh,
)
from datasets.io.storage import (
    atomic_write,
    check_writable,
    checksum_files,
    child_folder,
    find_folder_holding,
    write_json,
)

__all__ = [
    "MESH_FORMATS",
    "POINT_FORMATS",
    "InputError",
    "PolygonMesh",
    "atomic_write",
    "check_writable",
    "checksum_files",
    "child_folder",
    "fan_triangulate",
    "find_folder_holding",
    "line_of_row",
    "read_pid",
    "read_points",
    "read_polygon_mesh",
    "read_table",
    "read_val",
    "read_vts",
    "write_colored_ply",
    "write_json",
    "write_pid",
    "write_val",
]
