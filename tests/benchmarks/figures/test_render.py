"""The software renderer and ``pcsal render``: sizes, colours where the map changes, occlusion."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
import trimesh
from matplotlib.image import imread

from benchmarks.cli import main
from benchmarks.figures.files import save_figure
from benchmarks.figures.render import (
    COLORBAR_BAND,
    MARGIN,
    Panel,
    best_view,
    camera_rotation,
    parse_view,
    rasterise,
    render_grid,
    render_maps,
)
from datasets.io import write_val
from tests.support.shapes import fibonacci_sphere

VIRIDIS = matplotlib.colormaps["viridis"]


@pytest.fixture(scope="module")
def sphere() -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=3)


def half_map(vertices: np.ndarray) -> np.ndarray:
    """1 on the +x half, 0 on the -x half."""
    return (vertices[:, 0] > 0).astype(np.float64)


def is_yellow(rgb: np.ndarray) -> np.ndarray:
    """High end of viridis (0.99, 0.91, 0.14), whatever the shading."""
    return (rgb[..., 0] > 2 * rgb[..., 2]) & (rgb[..., 1] > 2 * rgb[..., 2])


def is_purple(rgb: np.ndarray) -> np.ndarray:
    """Low end of viridis (0.27, 0.00, 0.33), whatever the shading."""
    return (rgb[..., 2] > rgb[..., 1] + 0.08) & (rgb[..., 0] > rgb[..., 1] + 0.05)


def covered(image: np.ndarray) -> np.ndarray:
    return (image < 0.999).any(axis=-1)


# ---------------------------------------------------------------- camera


def test_named_and_numeric_views():
    assert parse_view("front") == (0.0, 0.0)
    assert parse_view("30,-10") == (30.0, -10.0)
    assert parse_view((15, 5)) == (15.0, 5.0)
    with pytest.raises(ValueError, match=r"sideways.*front"):
        parse_view("sideways")
    with pytest.raises(ValueError, match="AZIMUTH,ELEVATION"):
        parse_view("30,abc")


@pytest.mark.parametrize(
    "view", ["front", "back", "left", "right", "top", "bottom", "iso", "33,71"]
)
@pytest.mark.parametrize("up", ["y", "z"])
def test_camera_is_a_rotation(view, up):
    rotation = camera_rotation(view, up)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)


def test_camera_axes():
    # the axis that faces the viewer (third row) and the one drawn up (second row)
    np.testing.assert_allclose(camera_rotation("front")[2], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(camera_rotation("right")[2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(camera_rotation("top")[2], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(camera_rotation("front", up="z")[1], [0, 0, 1], atol=1e-12)
    with pytest.raises(ValueError, match="up 'w'"):
        camera_rotation("front", up="w")


@pytest.mark.parametrize(("direction", "azimuth"), [((1, 0, 0), 90.0), ((0, 0, -1), 180.0)])
def test_best_view_faces_the_salient_cap(sphere, direction, azimuth):
    cap = (sphere.vertices @ np.array(direction, dtype=float) > 0.8).astype(np.float64)
    assert best_view(sphere.vertices, sphere.faces, cap) == (azimuth, 20.0)
    assert best_view(sphere.vertices, None, cap)[0] == azimuth


# ---------------------------------------------------------------- rasteriser


def test_half_sphere_gives_two_colour_regions(sphere):
    raster = rasterise(sphere.vertices, sphere.faces, view="front", size=(200, 160))
    image = raster.image(half_map(sphere.vertices))
    assert image.shape == (160, 200, 3)
    row = image[80]
    # +x is drawn on the right: yellow there, purple on the left, white outside
    assert is_yellow(row[140]) and is_purple(row[60])
    np.testing.assert_allclose(row[2], 1.0)
    # inside the silhouette (no edge blending) and away from the triangles crossing x = 0
    rows, cols = np.mgrid[:160, :200]
    inside = (rows + 0.5 - 80) ** 2 + (cols + 0.5 - 100) ** 2 < (0.85 * 80 * (1 - 2 * MARGIN)) ** 2
    on_right, on_left = inside & (cols > 112), inside & (cols < 88)
    assert is_yellow(image)[on_right].mean() > 0.99
    assert is_purple(image)[on_left].mean() > 0.99
    gap = np.linalg.norm(image[on_right].mean(axis=0) - image[on_left].mean(axis=0))
    assert gap > 0.5


def test_sphere_covers_a_disc(sphere):
    raster = rasterise(sphere.vertices, sphere.faces, size=(300, 300), supersample=1)
    coverage = len(raster.pixels) / 300**2
    # an orthographic sphere fills a disc whose diameter is the panel minus margins
    assert coverage == pytest.approx(np.pi / 4 * (1 - 2 * MARGIN) ** 2, rel=0.03)


def test_triangle_interpolates_linearly():
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.2, 1.0, 0.0]])
    faces = np.array([[0, 1, 2]])
    raster = rasterise(vertices, faces, size=(64, 64), supersample=1)
    values = vertices[:, 0]
    at_pixel = np.einsum("pk,pk->p", raster.weights, values[raster.corners])
    row, col = np.divmod(raster.pixels, 64)
    design = np.column_stack([col, row, np.ones_like(col)])
    coefficients, *_ = np.linalg.lstsq(design, at_pixel, rcond=None)
    np.testing.assert_allclose(design @ coefficients, at_pixel, atol=1e-9)
    assert coefficients[0] > 0 and abs(coefficients[1]) < 1e-9
    assert at_pixel.min() >= 0.0 and at_pixel.max() <= 1.0


def test_nearer_surface_hides_farther_one():
    near = trimesh.creation.box(extents=(2.0, 2.0, 0.01))
    near.apply_translation((0, 0, 1.0))
    far = trimesh.creation.box(extents=(1.0, 1.0, 0.01))
    far.apply_translation((0, 0, -1.0))
    vertices = np.vstack([near.vertices, far.vertices])
    faces = np.vstack([near.faces, far.faces + len(near.vertices)])
    values = np.r_[np.ones(len(near.vertices)), np.zeros(len(far.vertices))]
    front = rasterise(vertices, faces, view="front", size=(100, 100)).image(values)
    back = rasterise(vertices, faces, view="back", size=(100, 100)).image(values)
    assert is_yellow(front[50, 50]) and is_yellow(front[10, 10])
    assert is_purple(back[50, 50]) and is_yellow(back[10, 10])


def test_point_cloud_splats_close_the_surface():
    points = fibonacci_sphere(3000)
    raster = rasterise(points, None, view="front", size=(200, 200))
    image = raster.image(half_map(points))
    assert is_yellow(image[100, 150]) and is_purple(image[100, 50])
    rows, cols = np.mgrid[:200, :200]
    radius = 100 * (1 - 2 * MARGIN)
    disc = (rows + 0.5 - 100) ** 2 + (cols + 0.5 - 100) ** 2 < (0.9 * radius) ** 2
    assert covered(image)[disc].mean() > 0.99


def test_value_range_sets_the_colour_scale(sphere):
    raster = rasterise(sphere.vertices, sphere.faces, size=(80, 80))
    n = len(sphere.vertices)
    np.testing.assert_allclose(
        raster.image(np.full(n, 1.0), value_range=(0.0, 2.0)),
        raster.image(np.full(n, 0.5), value_range=(0.0, 1.0)),
    )
    # values outside the range are clipped to its ends
    np.testing.assert_allclose(raster.image(np.full(n, 5.0)), raster.image(np.ones(n)))
    with pytest.raises(ValueError, match="value_range"):
        raster.image(np.ones(n), value_range=(1.0, 1.0))


def test_shading_varies_over_a_uniform_map(sphere):
    image = rasterise(sphere.vertices, sphere.faces, size=(120, 120)).image(
        np.full(len(sphere.vertices), 0.5)
    )
    brightness = image[covered(image)].sum(axis=1)
    assert brightness.max() - brightness.min() > 0.5  # lit side vs limb


def test_bad_shapes_and_maps_are_refused(sphere):
    with pytest.raises(ValueError, match="vertices"):
        rasterise(np.zeros((4, 2)), None)
    with pytest.raises(ValueError, match="faces"):
        rasterise(sphere.vertices, np.array([[0, 1, 10**6]]))
    with pytest.raises(ValueError, match="size"):
        rasterise(sphere.vertices, sphere.faces, size=(2, 2))
    raster = rasterise(sphere.vertices, sphere.faces, size=(40, 40))
    n = len(sphere.vertices)
    with pytest.raises(ValueError, match=f"map has 3 values but the shape has {n} vertices"):
        raster.image(np.ones(3))
    bad = np.ones(len(sphere.vertices))
    bad[5] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        raster.image(bad)
    with pytest.raises(ValueError, match="cmap 'nope'"):
        raster.image(np.ones(len(sphere.vertices)), cmap="nope")


# ---------------------------------------------------------------- figures


@pytest.mark.parametrize("size", [(640, 360), (517, 333)])
def test_png_has_requested_size_and_shows_the_map(sphere, tmp_path, size):
    values = half_map(sphere.vertices)
    figure = render_maps(sphere.vertices, sphere.faces, [values, 1 - values],
                         titles=["half", "other half"], title="sphere", size=size)
    (path,) = save_figure(figure, tmp_path / "fig.png")
    image = imread(path)[..., :3]
    assert image.shape[:2] == (size[1], size[0])
    panels = image[:, : size[0] - COLORBAR_BAND]
    assert covered(panels).mean() > 0.1
    width = panels.shape[1]
    yellow_cols = np.nonzero(is_yellow(panels))[1]
    purple_cols = np.nonzero(is_purple(panels))[1]
    # first panel: purple left of yellow; second panel: the reverse
    half = width // 2
    assert np.median(purple_cols[purple_cols < half]) < np.median(yellow_cols[yellow_cols < half])
    assert np.median(purple_cols[purple_cols > half]) > np.median(yellow_cols[yellow_cols > half])


def test_rendering_is_deterministic(sphere, tmp_path):
    values = half_map(sphere.vertices)
    for name in ("a.png", "b.png"):
        figure = render_maps(sphere.vertices, sphere.faces, [values], views=["front", "iso"],
                             size=(300, 400))
        save_figure(figure, tmp_path / name)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_figure_errors(sphere, tmp_path):
    values = half_map(sphere.vertices)
    with pytest.raises(ValueError, match=r"map 2 \(b\): map has 7 values"):
        render_maps(sphere.vertices, sphere.faces, [values, np.ones(7)], titles=["a", "b"])
    with pytest.raises(ValueError, match="too small"):
        render_maps(sphere.vertices, sphere.faces, [values], size=(60, 40))
    with pytest.raises(ValueError, match="every row"):
        panel = Panel(sphere.vertices, sphere.faces, values)
        render_grid([[panel, panel], [panel]])
    figure = render_maps(sphere.vertices, sphere.faces, [values], size=(200, 150))
    with pytest.raises(ValueError, match="PNG"):
        save_figure(figure, tmp_path / "fig.jpg")


def test_empty_cells_are_marked(sphere):
    values = half_map(sphere.vertices)
    figure = render_grid([[Panel(sphere.vertices, sphere.faces, values), None]])
    texts = [t.get_text() for ax in figure.axes for t in ax.texts]
    assert "no map" in texts


# ---------------------------------------------------------------- command line


@pytest.fixture
def sphere_files(sphere, tmp_path):
    mesh = tmp_path / "sphere.off"
    sphere.export(mesh)
    good = tmp_path / "half.val"
    write_val(good, half_map(sphere.vertices))
    return mesh, good


def test_cli_writes_the_figure(sphere_files, tmp_path, capsys):
    mesh, good = sphere_files
    out = tmp_path / "out" / "fig.png"
    code = main(["render", str(mesh), "--saliency", str(good), "--saliency", str(good),
                 "--title", "A", "--title", "B", "--view", "best", "--view", "30,20",
                 "--size", "700x500", "-o", str(out)])
    assert code == 0
    assert str(out) in capsys.readouterr().out
    image = imread(out)
    assert image.shape[:2] == (500, 700)
    assert is_yellow(image[..., :3]).sum() > 1000


def test_cli_points_option_draws_a_cloud(sphere_files, tmp_path):
    mesh, good = sphere_files
    out = tmp_path / "cloud.png"
    assert main(["render", str(mesh), "--saliency", str(good), "--points", "-o", str(out)]) == 0
    assert covered(imread(out)[..., :3]).mean() > 0.1


def test_cli_map_length_mismatch(sphere_files, tmp_path, capsys):
    mesh, _ = sphere_files
    short = tmp_path / "short.val"
    write_val(short, np.ones(10))
    code = main(["render", str(mesh), "--saliency", str(short), "-o", str(tmp_path / "f.png")])
    assert code == 2
    err = capsys.readouterr().err
    assert "short.val" in err and "10 values" in err
    assert not (tmp_path / "f.png").exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--title", "only", "--title", "too many"], "--title given 2"),
        (["--size", "big"], "WIDTHxHEIGHT"),
        (["--view", "sideways"], "sideways"),
        (["--range", "1,0"], "LOW must be smaller"),
    ],
)
def test_cli_bad_options(sphere_files, tmp_path, capsys, extra, message):
    mesh, good = sphere_files
    code = main(["render", str(mesh), "--saliency", str(good), *extra,
                 "-o", str(tmp_path / "f.png")])
    assert code == 2
    assert message in capsys.readouterr().err


def test_cli_unreadable_files(sphere_files, tmp_path, capsys):
    mesh, good = sphere_files
    broken = tmp_path / "broken.off"
    broken.write_text("not a mesh\n")
    out = str(tmp_path / "f.png")
    assert main(["render", str(broken), "--saliency", str(good), "-o", out]) == 2
    assert "broken.off" in capsys.readouterr().err
    missing = tmp_path / "missing.val"
    assert main(["render", str(mesh), "--saliency", str(missing), "-o", out]) == 2
    assert "missing.val: no such file" in capsys.readouterr().err


@pytest.mark.realdata
def test_renders_a_shrec_mesh_with_its_published_map(shared_data, tmp_path):
    from datasets.io import read_points, read_val

    vertices, faces = read_points(shared_data / "shrec07-psb" / "Meshes" / "305.off")
    values = read_val(shared_data / "tasse2016" / "CS" / "Saliency" / "305.val", len(vertices))
    (path,) = save_figure(render_maps(vertices, faces, [values], titles=["CS"], size=(420, 380)),
                       tmp_path / "305.png")
    image = imread(path)[..., :3]
    assert image.shape[:2] == (380, 420)
    assert covered(image[:, : 420 - COLORBAR_BAND]).mean() > 0.2
