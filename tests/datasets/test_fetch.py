"""``pcsal datasets fetch`` against a local HTTP server on 127.0.0.1 serving a fixture zip."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from benchmarks.cli import main
from datasets.fetch import FetchError, download, fetch_shrec07
from datasets.shrec07 import Shrec07Dataset
from tests.support.dataset_layouts import make_public_layout, make_schelling
from tests.support.fixture_server import FixtureServer


def schelling_zip(tmp_path) -> bytes:
    """A small SchellingData.zip: 3 models, maps, participants and incompressible padding."""
    root = make_schelling(tmp_path / "src" / "SchellingData")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(root.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(root.parent).as_posix())
        padding = np.random.default_rng(0).bytes(150_000)
        archive.writestr(zipfile.ZipInfo("SchellingData/padding.bin"), padding)  # stored
    return buffer.getvalue()


@pytest.fixture
def payload(tmp_path):
    return schelling_zip(tmp_path)


@pytest.fixture
def serve():
    servers = []

    def start(payload, **kwargs):
        servers.append(FixtureServer(payload, **kwargs))
        return servers[-1]

    yield start
    for server in servers:
        server.close()


def quiet(message):
    pass


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def test_interrupted_transfer_is_resumed_with_a_range_request(tmp_path, payload, serve):
    server = serve(payload, cut_first_at=len(payload) // 3)
    dest = tmp_path / "cache"
    folder = fetch_shrec07(dest, server.url, timeout=10, log=quiet)
    assert server.ranges == [None, f"bytes={len(payload) // 3}-"]
    assert folder == dest / "shrec07"
    assert leftovers(dest) == ["shrec07"]  # no archive, no .part, no staging folder
    dataset = Shrec07Dataset(folder)
    assert dataset.root == folder / "SchellingData"
    assert dataset.ids == ["1", "2", "21"] and dataset.has_ground_truth
    assert len(dataset.load("21").participants) == 3


def test_resume_across_calls(tmp_path, payload, serve):
    server = serve(payload, cut_first_at=1000)
    dest = tmp_path / "cache"
    with pytest.raises(FetchError, match="Run the command again to resume"):
        fetch_shrec07(dest, server.url, attempts=1, timeout=10, log=quiet)
    assert (dest / "SchellingData.zip.part").stat().st_size == 1000
    assert not (dest / "shrec07").exists()
    fetch_shrec07(dest, server.url, attempts=1, timeout=10, log=quiet)
    assert server.ranges == [None, "bytes=1000-"]
    assert (dest / "shrec07" / "SchellingData" / "Meshes" / "1.off").is_file()


def test_server_ignoring_range_restarts_from_zero(tmp_path, payload, serve):
    server = serve(payload, cut_first_at=5000, honour_range=False)
    target = download(server.url, tmp_path / "a.zip", timeout=10, log=quiet)
    assert server.ranges == [None, "bytes=5000-"]
    assert target.read_bytes() == payload


def test_unsatisfiable_range(tmp_path, payload, serve):
    server = serve(payload)
    part = tmp_path / "a.zip.part"
    part.write_bytes(payload)  # complete, but never renamed
    assert download(server.url, tmp_path / "a.zip", log=quiet).read_bytes() == payload
    part.write_bytes(payload + b"junk")  # longer than the file: start again
    assert download(server.url, tmp_path / "a.zip", log=quiet).read_bytes() == payload
    assert server.ranges == [f"bytes={len(payload)}-", f"bytes={len(payload) + 4}-", None]


def test_size_is_checked(tmp_path, payload, serve):
    server = serve(payload, cut_every=1000)
    with pytest.raises(FetchError, match=f"got 2000 of {len(payload)} bytes"):
        download(server.url, tmp_path / "a.zip", attempts=2, timeout=10, log=quiet)
    with pytest.raises(FetchError, match="are expected"):
        download(serve(payload).url, tmp_path / "b.zip", expected_size=10, timeout=10, log=quiet)


def test_corrupt_archive_is_deleted_and_nothing_is_extracted(tmp_path, payload, serve):
    corrupt = bytearray(payload)
    middle = payload.index(b"padding.bin") + 70_000  # inside the stored padding
    corrupt[middle] ^= 0xFF
    dest = tmp_path / "cache"
    with pytest.raises(FetchError, match=r"padding\.bin.*CRC"):
        fetch_shrec07(dest, serve(bytes(corrupt)).url, timeout=10, log=quiet)
    assert leftovers(dest) == []
    with pytest.raises(FetchError, match="not a valid zip archive"):
        fetch_shrec07(dest, serve(b"<html>moved</html>").url, timeout=10, log=quiet)
    assert leftovers(dest) == []


def test_unsafe_member_paths_are_refused(tmp_path, serve):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("../outside.txt", "x")
    dest = tmp_path / "cache"
    with pytest.raises(FetchError, match="unsafe member path"):
        fetch_shrec07(dest, serve(buffer.getvalue()).url, timeout=10, log=quiet)
    assert leftovers(dest) == [] and not (tmp_path / "outside.txt").exists()


def test_http_error(tmp_path, payload, serve):
    server = serve(payload)
    with pytest.raises(FetchError, match="HTTP 404"):
        fetch_shrec07(tmp_path, server.url.replace(".zip", ".rar"), timeout=10, log=quiet)


def test_present_folder_is_kept_unless_forced(tmp_path, payload, serve):
    server = serve(payload)
    dest = tmp_path / "cache"
    fetch_shrec07(dest, server.url, timeout=10, log=quiet)
    marker = dest / "shrec07" / "marker"
    marker.write_text("old")
    fetch_shrec07(dest, server.url, timeout=10, log=quiet)
    assert len(server.ranges) == 1 and marker.exists()
    fetch_shrec07(dest, server.url, force=True, timeout=10, log=quiet)
    assert len(server.ranges) == 2 and not marker.exists()
    assert leftovers(dest) == ["shrec07"]


def test_cli_fetch_and_list(tmp_path, payload, serve, capsys):
    server = serve(payload, cut_first_at=20_000)
    dest = tmp_path / "cache"
    assert main(["datasets", "fetch", "shrec07", "--dest", str(dest), "--url", server.url]) == 0
    out = capsys.readouterr()
    assert "resuming at byte 20000" in out.err
    assert "3 of 400 meshes" in out.out
    assert f"use it as --dataset shrec07:{dest / 'shrec07'}" in out.out
    assert main(["datasets", "list", "--dest", str(dest)]) == 0
    listing = capsys.readouterr().out
    assert "synthetic (seed 0): 24 generated models" in listing
    assert f"shrec07 at {dest / 'shrec07' / 'SchellingData'}: 3 of 400 meshes" in listing
    assert main(["datasets", "fetch", "shrec07", "--dest", str(tmp_path / "x"),
                 "--url", server.url.replace(".zip", ".gz")]) == 2
    assert "pcsal: error:" in capsys.readouterr().err


def test_cli_fetch_of_the_public_layout(tmp_path, serve, capsys):
    top = make_public_layout(tmp_path / "src")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for path in sorted(top.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(top).as_posix())
    server = serve(buffer.getvalue())
    assert main(["datasets", "fetch", "shrec07", "--dest", str(tmp_path / "cache"),
                 "--url", server.url]) == 0
    out = capsys.readouterr().out
    assert f"shrec07 at {tmp_path / 'cache' / 'shrec07' / 'SchellingData' / 'SchellingData'}" in out
    assert "participants: 9 files in SchellingData/RawData/" in out
    assert "per-model <id>.pid in SchellingData/Points/: checked" in out


def test_cli_list_without_data_and_info(tmp_path, capsys):
    assert main(["datasets", "list", "--dest", str(tmp_path)]) == 0
    assert "shrec07: not in" in capsys.readouterr().out
    assert main(["datasets", "info", "synthetic", "--points", "surface", "--n-points", "300"]) == 0
    out = capsys.readouterr().out
    assert "points=surface, n_points=300" in out and "blob: 4 models" in out
    assert main(["datasets", "info", "nothing"]) == 2
    assert "unknown dataset 'nothing'" in capsys.readouterr().err
