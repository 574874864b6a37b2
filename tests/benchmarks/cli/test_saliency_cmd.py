"""``pcsal saliency``: every input format, the outputs, and every bad-input case."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.cli import main
from datasets.io import read_points, read_val
from datasets.synthetic import bumpy_sphere_cloud
from saliency.scs import SparseCodingSaliency

POINTS = bumpy_sphere_cloud(400, seed=5)
FLAGS = ["--radius", "0.15"]


def scs_map(points: np.ndarray, **params) -> np.ndarray:
    """SCS map of a bare cloud with the given parameters."""
    return SparseCodingSaliency(**params).compute(points)


def _write(path, points, faces=None):
    suffix = path.suffix
    if suffix == ".npy":
        np.save(path, points)
    elif suffix in (".xyz", ".txt"):
        np.savetxt(path, points, fmt="%.17g")
    elif suffix == ".off":
        faces = np.zeros((0, 3), int) if faces is None else faces
        with open(path, "w") as handle:
            handle.write(f"OFF\n{len(points)} {len(faces)} 0\n")
            np.savetxt(handle, points, fmt="%.17g")
            np.savetxt(handle, np.column_stack([np.full(len(faces), 3), faces]), fmt="%d")
    elif suffix == ".obj":
        with open(path, "w") as handle:
            np.savetxt(handle, points, fmt="v %.17g %.17g %.17g")
            np.savetxt(handle, faces + 1, fmt="f %d %d %d")
    else:
        import trimesh

        trimesh.Trimesh(points, faces, process=False).export(path)
    return path


@pytest.fixture(scope="module")
def expected() -> np.ndarray:
    return scs_map(POINTS, radius=0.15)


@pytest.mark.parametrize("suffix", [".off", ".ply", ".obj", ".xyz", ".txt", ".npy"])
def test_round_trip_every_format(tmp_path, suffix, expected, capsys):
    # faces over every vertex (a mesh's vertices are its points)
    strip = np.arange(len(POINTS) - 2)
    faces = np.column_stack([strip, strip + 1, strip + 2])
    source = _write(tmp_path / f"cloud{suffix}", POINTS, faces)
    output = tmp_path / "map.val"
    assert main(["saliency", str(source), "-o", str(output), *FLAGS]) == 0
    assert str(output) in capsys.readouterr().out
    values = read_val(output, n_expected=len(POINTS))
    assert np.allclose(values, expected, atol=1e-6)


def test_default_output_and_coloured_ply(tmp_path, expected):
    source = _write(tmp_path / "shape.xyz", POINTS)
    ply = tmp_path / "coloured.ply"
    assert main(["saliency", str(source), "--ply", str(ply), *FLAGS]) == 0
    assert np.allclose(read_val(tmp_path / "shape.val"), expected, atol=1e-6)
    vertices, _ = read_points(ply)
    assert np.allclose(vertices, POINTS, atol=1e-5)
    assert "property float saliency" in ply.read_text()


def test_scs_flags_and_params_reach_the_method(tmp_path):
    source = _write(tmp_path / "shape.npy", POINTS)
    out = tmp_path / "a.val"
    flags = ["--lam", "0.4", "--fusion", "sum", "--k-min", "6", "--feature-scaling", "rank"]
    assert main(["saliency", str(source), "-o", str(out), *FLAGS, *flags]) == 0
    direct = scs_map(POINTS, radius=0.15, lam=0.4, fusion="sum", k_min=6,
                                    feature_scaling="rank")
    assert np.allclose(read_val(out), direct, atol=1e-6)
    assert main(["saliency", str(source), "-o", str(out), "--param", "radius=0.15",
                 "--param", "lam=0.4", "--fusion", "sum", "--k-min", "6",
                 "--feature-scaling", "rank"]) == 0
    assert np.allclose(read_val(out), direct, atol=1e-6)


def test_other_registered_method(tmp_path):
    source = _write(tmp_path / "shape.npy", POINTS)
    out = tmp_path / "rs.val"
    assert main(["saliency", str(source), "-o", str(out), "--method", "rs",
                 "--param", "seed=3"]) == 0
    assert np.allclose(read_val(out), np.random.default_rng(3).random(len(POINTS)), atol=1e-8)


def test_help_documents_every_scs_parameter(capsys):
    from saliency.scs import SparseCodingSaliency

    with pytest.raises(SystemExit):
        main(["saliency", "--help"])
    text = capsys.readouterr().out
    for name in SparseCodingSaliency.param_names():
        assert "--" + name.replace("_", "-") in text


def _bad_cases(tmp_path):
    rng = np.random.default_rng(0)
    nan = POINTS.copy()
    nan[7, 1] = np.nan
    unknown = tmp_path / "cloud.stl3"
    unknown.write_text("1 2 3\n")
    return {
        "missing": (tmp_path / "missing.ply", "no such file"),
        "unknown format": (unknown, "unknown point-cloud format"),
        "too few": (_write(tmp_path / "few.xyz", POINTS[:8]), "fewer than"),
        "nan": (_write(tmp_path / "nan.xyz", nan), "NaN"),
        "identical": (_write(tmp_path / "same.npy", np.ones((50, 3))), "identical"),
        "collinear": (_write(tmp_path / "line.npy", np.outer(rng.random(50), [1, 2, 3])),
                      "collinear"),
        # squares of 1e300 overflow: once a silent all-zero map
        "overflow": (_write(tmp_path / "huge.npy", POINTS * 1e300), "overflow"),
    }


@pytest.mark.parametrize(
    "case", ["missing", "unknown format", "too few", "nan", "identical", "collinear", "overflow"]
)
def test_bad_input_exits_non_zero_naming_the_file(tmp_path, capsys, case):
    path, message = _bad_cases(tmp_path)[case]
    assert main(["saliency", str(path), "-o", str(tmp_path / "x.val")]) == 2
    error = capsys.readouterr().err
    assert str(path) in error and message in error
    assert not (tmp_path / "x.val").exists()


def test_scs_flag_with_another_method_is_an_error(tmp_path, capsys):
    source = _write(tmp_path / "shape.npy", POINTS)
    assert main(["saliency", str(source), "--method", "rs", "--lam", "0.5"]) == 2
    assert "--lam" in capsys.readouterr().err


def test_duplicates_and_flat_clouds_are_handled(tmp_path):
    rng = np.random.default_rng(1)
    doubled = np.vstack([POINTS, POINTS[:100]])
    plane = np.column_stack([rng.random((300, 2)), np.full(300, 2.0)])
    for name, points in (("dup.npy", doubled), ("flat.npy", plane)):
        out = tmp_path / (name + ".val")
        assert main(["saliency", str(_write(tmp_path / name, points)), "-o", str(out)]) == 0
        values = read_val(out, n_expected=len(points))
        assert values.min() >= 0 and values.max() <= 1
