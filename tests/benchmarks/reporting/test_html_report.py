"""index.html of a report and the page of ``pcsal view``: built right, and working in a browser.

The browser tests open the pages in headless Chromium (Debian's package,
driven by playwright) with software WebGL and check what a person would: no
page error, no request leaving the file, every 3-D viewer draws, another map
in a ``<select>`` changes the picture, a header click sorts a table, a hovered
bar names its method and class. They skip only where no Chromium exists.
"""

from __future__ import annotations

import base64
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.figures.headless import browser_page, chromium_path
from benchmarks.figures.viewer import (
    GROUND_TRUTH,
    SELECTED_POINTS,
    ViewerMap,
    display_shape,
    quantise,
    scene_data,
)
from benchmarks.reporting.markdown_html import inline, markdown_to_html
from datasets.io import write_val
from tests.support.shapes import fibonacci_sphere

MODELS = "spiky_sphere_1,rounded_box_1"
needs_chromium = pytest.mark.skipif(
    chromium_path() is None,
    reason="no Chromium on this machine (apt-get install chromium; .ci/run installs it)",
)


# ----------------------------------------------------------------------------- building blocks


def test_quantise_spans_the_range_and_round_trips_within_half_a_level():
    values = np.array([2.0, 3.0, 4.0, 2.5, np.nan])
    levels, low, high = quantise(values)
    assert (low, high) == (2.0, 4.0)
    assert levels.dtype == np.uint8
    assert levels.tolist() == [0, 128, 255, 64, 0]  # round(255 * 0.25) = 64
    back = low + levels[:4] / 255 * (high - low)
    assert np.abs(back - values[:4]).max() <= 0.5 / 255 * (high - low) + 1e-12
    assert quantise(np.full(3, 7.0))[0].tolist() == [0, 0, 0]


def test_display_shape_decimates_meshes_and_carries_maps_as_cluster_means():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=4)  # 2562 vertices
    shape = display_shape(sphere.vertices, sphere.faces, max_vertices=600)
    assert shape.decimated and len(shape.vertices) < 1200
    values = sphere.vertices[:, 2].copy()
    shown = shape.carry(values)
    for display_vertex in (0, len(shape.vertices) // 2):
        members = shape.cluster == display_vertex
        assert shown[display_vertex] == pytest.approx(values[members].mean())
    assert shape.carry_points(np.array([5, 5, 7])).tolist() == sorted(
        set(shape.cluster[[5, 7]].tolist()))
    small = display_shape(sphere.vertices, sphere.faces, max_vertices=5000)
    assert not small.decimated and small.faces is sphere.faces


def test_display_shape_of_a_cloud_is_a_seeded_subset():
    points = fibonacci_sphere(3000)
    first = display_shape(points, None, max_vertices=500, seed=1)
    again = display_shape(points, None, max_vertices=500, seed=1)
    assert first.faces is None and len(first.vertices) == 500
    np.testing.assert_array_equal(first.vertices, again.vertices)
    # every point is carried to its nearest shown point
    d = np.linalg.norm(points[:, None] - first.vertices[None], axis=2)
    np.testing.assert_array_equal(first.cluster, d.argmin(axis=1))


def test_scene_stores_geometry_once_in_binary_and_maps_in_eight_bits():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    values = sphere.vertices[:, 0]
    scene = scene_data(sphere.vertices, sphere.faces, [
        ViewerMap("x", values, caption="AUC 0.5"),
        ViewerMap(GROUND_TRUTH, values ** 2),
        ViewerMap(SELECTED_POINTS, points=np.array([3, 1, 3])),
    ])
    positions = np.frombuffer(base64.b64decode(scene["positions"]), "<f4").reshape(-1, 3)
    centre = (sphere.vertices.max(0) + sphere.vertices.min(0)) / 2
    np.testing.assert_allclose(positions, sphere.vertices - centre, atol=1e-6)
    faces = np.frombuffer(base64.b64decode(scene["faces"]), "<u4").reshape(-1, 3)
    np.testing.assert_array_equal(faces, sphere.faces)
    levels = np.frombuffer(base64.b64decode(scene["maps"][0]["values"]), np.uint8)
    np.testing.assert_array_equal(levels, quantise(values)[0])
    assert scene["maps"][0]["caption"] == "AUC 0.5"
    points = np.frombuffer(base64.b64decode(scene["maps"][2]["points"]), "<u4")
    assert points.tolist() == [1, 3]
    assert "values" not in scene["maps"][2]
    assert np.linalg.norm(scene["view"]) == pytest.approx(1, abs=1e-5)


@pytest.mark.parametrize("up", ["y", "z"])
def test_the_opening_view_faces_the_salient_side_and_turns_about_the_up_axis(up):
    points = fibonacci_sphere(800)
    towards_x = scene_data(points, None, [ViewerMap("x", (points[:, 0] > 0.7) * 1.0)], up=up)
    assert towards_x["view"][0] > 0.8
    assert towards_x["up"] == ([0, 1, 0] if up == "y" else [0, 0, 1])
    # salient at the top: the elevation is capped, so the camera stays beside the up axis
    top = (points[:, 1 if up == "y" else 2] > 0.7) * 1.0
    view = np.array(scene_data(points, None, [ViewerMap("top", top)], up=up)["view"])
    assert view @ towards_x["up"] == pytest.approx(np.sin(np.radians(30)), abs=1e-6)
    assert scene_data(points, None, [ViewerMap("flat", np.ones(800))])["view"] == [0, 0, 1]


def test_scene_rejects_a_map_of_the_wrong_length_and_points_out_of_range():
    points = fibonacci_sphere(50)
    with pytest.raises(ValueError, match="expected 50 values"):
        scene_data(points, None, [ViewerMap("short", np.zeros(49))])
    with pytest.raises(ValueError, match=r"\[0, 49\]"):
        scene_data(points, None, [ViewerMap("x", np.zeros(50)),
                                  ViewerMap(SELECTED_POINTS, points=np.array([50]))])


def test_markdown_tables_become_sortable_with_the_average_row_pinned(tmp_path):
    text = ("# Title\n\n* dataset: `syn` — **bold**\n\n| class | a \\| b | c |\n|---|---|---|\n"
            "| cup | 0.5 ± 0.1* | 1 |\n| Average | 0.6 ± 0.1 | 2 |\n\n"
            "see [sweep](../s/report/index.md) and [csv](t.csv)\n")
    body = markdown_to_html(text, tmp_path)
    assert '<h1 id="title">Title</h1>' in body
    assert "<li>dataset: <code>syn</code> — <strong>bold</strong></li>" in body
    assert '<table class="sortable">' in body and "<th>a | b</th>" in body
    assert '<tr data-pinned="1"><td>Average</td>' in body
    assert '<tr><td>cup</td><td>0.5 ± 0.1*</td>' in body
    assert 'href="../s/report/index.html"' in body and 'href="t.csv"' in body
    assert inline("<b> `x<y`") == "&lt;b&gt; <code>x&lt;y</code>"


def test_markdown_images_are_embedded_or_replaced(tmp_path):
    (tmp_path / "figures").mkdir()
    png = b"\x89PNG fake"
    (tmp_path / "figures" / "a.png").write_bytes(png)
    body = markdown_to_html("![A](figures/a.png)\n\n![B](figures/b.png)\n\n![C](figures/c.png)\n",
                            tmp_path, replace_images={"figures/c.png": "<div>chart</div>"})
    assert "data:image/png;base64," + base64.b64encode(png).decode() in body
    assert "[figure figures/b.png not available]" in body
    assert "<div>chart</div>" in body and "c.png" not in body


# ----------------------------------------------------------------------------- pages


def cli(*args: str) -> int:
    return main(list(args))


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """index.html of a small synthetic run (``pcsal run ... --report``)."""
    root = tmp_path_factory.mktemp("html_report")
    code = cli("run", "--dataset", "synthetic", "--models", MODELS, "--methods", "rs,cs,hs",
               "--report", "--runs-dir", str(root / "runs"), "--name", "small",
               "--cache-dir", str(root / "cache"), "--no-history", "--quiet")
    assert code == 0
    return root / "runs" / "small" / "report" / "index.html"


@pytest.fixture(scope="module")
def view_pages(tmp_path_factory) -> dict[str, Path]:
    """``pcsal view`` pages of a mesh (with truth and points) and of a bare cloud."""
    import trimesh

    root = tmp_path_factory.mktemp("view")
    sphere = trimesh.creation.icosphere(subdivisions=4)
    sphere.export(root / "sphere.off")
    vertices = sphere.vertices
    write_val(root / "height.val", vertices[:, 1])
    write_val(root / "side.val", vertices[:, 0])
    write_val(root / "truth.val", np.exp(-8 * np.linalg.norm(vertices - vertices[0], axis=1)))
    (root / "p1.pid").write_text("0\n10\n")
    (root / "p2.pid").write_text("0\n42\n")
    cloud = fibonacci_sphere(4000)
    np.savetxt(root / "cloud.xyz", cloud)
    write_val(root / "cloud.val", cloud[:, 2])
    write_val(root / "cloud_x.val", cloud[:, 0])
    pages = {"mesh": root / "mesh.html", "cloud": root / "cloud.html",
             "decimated": root / "decimated.html"}
    assert cli("view", str(root / "sphere.off"), "--saliency", str(root / "height.val"),
               "--saliency", str(root / "side.val"), "--truth", str(root / "truth.val"),
               "--points", str(root / "p1.pid"), "--points", str(root / "p2.pid"),
               "-o", str(pages["mesh"])) == 0
    assert cli("view", str(root / "cloud.xyz"), "--saliency", str(root / "cloud.val"),
               "--saliency", str(root / "cloud_x.val"), "--title", "z", "--title", "x",
               "-o", str(pages["cloud"])) == 0
    assert cli("view", str(root / "sphere.off"), "--saliency", str(root / "height.val"),
               "--saliency", str(root / "side.val"), "--max-vertices", "600",
               "-o", str(pages["decimated"])) == 0
    return pages


def scenes(page: Path) -> list[dict]:
    text = page.read_text(encoding="utf-8")
    return [json.loads(m) for m in re.findall(
        r'<script type="application/json" id="scene-\d+">(.*?)</script>', text)]


def test_report_html_is_written_beside_index_md_with_the_reports_content(report):
    text = report.read_text(encoding="utf-8")
    assert report.with_suffix(".md").is_file()
    for heading in ("Agreement between maps", "Scores per method", "Table 1: AUC per class",
                    "3-D maps"):
        assert heading in text
    assert '<table class="sortable heat">' in text  # map agreement, shaded
    assert text.count('<div class="pcsal-chart" data-chart="chart-') == 3  # AUC, NSS, LCC per class
    found = scenes(report)
    assert len(found) == 2  # one model per class by default
    labels = [m["label"] for m in found[0]["maps"]]
    assert labels == ["rs", "cs", GROUND_TRUTH, SELECTED_POINTS]  # hs has no map
    assert found[0]["maps"][1]["caption"].startswith("cs on this model: AUC ")
    # nothing that could be fetched: no http(s) address in any src or href
    assert not re.search(r'(src|href)="(https?:)?//', text)


def test_view_page_errors_name_the_bad_argument(view_pages, capsys):
    folder = view_pages["mesh"].parent
    code = cli("view", str(folder / "sphere.off"), "--saliency", str(folder / "cloud.val"),
               "-o", str(folder / "bad.html"))
    assert code == 2
    assert "cloud.val" in capsys.readouterr().err
    assert not (folder / "bad.html").exists()
    assert cli("view", str(folder / "sphere.off"), "--saliency", str(folder / "side.val"),
               "--title", "a", "--title", "b", "-o", str(folder / "bad.html")) == 2


def test_view_page_scores_each_map_and_lists_truth_and_points(view_pages):
    mesh, = scenes(view_pages["mesh"])
    assert [m["label"] for m in mesh["maps"]] == ["height", "side", GROUND_TRUTH,
                                                  SELECTED_POINTS]
    assert re.match(r"height: AUC \d\.\d{3} · NSS -?\d+\.\d{3} · LCC", mesh["maps"][0]["caption"])
    assert mesh["maps"][3]["caption"].startswith("3 selected vertices from 2 file(s)")
    cloud, = scenes(view_pages["cloud"])
    assert cloud["faces"] is None and cloud["point_size"] > 0
    decimated, = scenes(view_pages["decimated"])
    assert decimated["n_vertices"] == 2562 and decimated["n_shown"] < 1200
    assert "decimated for display only; scores are computed on the full shape" in (
        view_pages["decimated"].read_text())


# ----------------------------------------------------------------------------- in a browser


def picture(element) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(element.screenshot())).convert("RGB"), dtype=float)


def assert_drawn(image: np.ndarray) -> None:
    """Not blank: a good part of the picture is not the white background, and it varies."""
    coloured = (np.abs(image - 255).sum(axis=2) > 30).mean()
    assert coloured > 0.03, f"only {coloured:.1%} of the view is drawn"
    assert image.std() > 10


def check_viewers(page) -> None:
    """Every viewer draws; a new choice in each <select> changes that view's picture."""
    viewers = page.query_selector_all(".pcsal-viewer")
    assert viewers
    for viewer in viewers:
        viewer.scroll_into_view_if_needed()
        page.wait_for_function("(e) => e.dataset.drawn", arg=viewer, timeout=60_000)
        stage = viewer.query_selector(".pv-stage")
        before = picture(stage)
        assert_drawn(before)
        for select in viewer.query_selector_all("select.pv-choice"):
            options = select.eval_on_selector_all("option", "os => os.map(o => o.value)")
            current = select.input_value()
            other = next(value for value in options if value != current)
            frames = int(viewer.get_attribute("data-frames"))
            select.select_option(other)
            page.wait_for_function("([e, n]) => Number(e.dataset.frames) > n",
                                   arg=[viewer, frames], timeout=30_000)
            after = picture(stage)
            assert np.abs(after - before).mean() > 0.5, "the picture did not change"
            before = after


@needs_chromium
def test_report_page_in_a_browser(report):
    with browser_page() as (page, log):
        page.goto(report.as_uri())
        page.wait_for_function("() => window.pcsalFirstDraw", timeout=60_000)
        check_viewers(page)

        table = page.locator("h2[id^=table-1-auc-per-class] ~ div.table-wrap table").first
        header = table.locator("thead th").filter(has_text=re.compile(r"^cs$"))
        column = table.locator("thead th").all_inner_texts().index("cs") + 1

        def rows() -> tuple[list[str], list[float]]:
            names = table.locator("tbody tr td:first-child").all_inner_texts()
            cells = table.locator(f"tbody tr td:nth-child({column})").all_inner_texts()
            return names, [float(text.split()[0]) for text in cells]

        original, _ = rows()
        orders = []
        for direction in ("ascending", "descending"):
            header.click()
            assert header.get_attribute("aria-sort") == direction
            names, values = rows()
            assert names[-1] == "Average"  # pinned
            assert values[:-1] == sorted(values[:-1], reverse=direction == "descending")
            orders.append(names)
        assert orders[0][:-1] == orders[1][-2::-1] and sorted(orders[0]) == sorted(original)
        assert original in orders and orders[0] != orders[1]  # the rows really moved

        bar = page.locator("[id^=table-1-auc-per-class] ~ .pcsal-chart rect.bar").first
        bar.hover()
        tip = page.locator(".pcsal-tip")
        assert tip.is_visible()
        assert re.fullmatch(r"rs · spiky_sphere: 0\.\d{3}( ± 0\.\d{3})?", tip.inner_text())
    assert log.errors == []
    assert log.remote_requests == []


@needs_chromium
@pytest.mark.parametrize("kind", ["mesh", "cloud", "decimated"])
def test_view_page_in_a_browser(view_pages, kind):
    with browser_page() as (page, log):
        page.goto(view_pages[kind].as_uri())
        check_viewers(page)
    assert log.errors == []
    assert log.remote_requests == []


@needs_chromium
def test_the_two_views_share_one_camera(view_pages):
    with browser_page() as (page, log):
        page.goto(view_pages["mesh"].as_uri())
        viewer = page.query_selector(".pcsal-viewer")
        page.wait_for_function("(e) => e.dataset.drawn", arg=viewer, timeout=60_000)
        stage = viewer.query_selector(".pv-stage")
        before = picture(stage)
        box = stage.bounding_box()
        frames = int(viewer.get_attribute("data-frames"))
        page.mouse.move(box["x"] + box["width"] * 0.25, box["y"] + box["height"] * 0.5)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] * 0.35, box["y"] + box["height"] * 0.4, steps=6)
        page.mouse.up()
        page.wait_for_function("([e, n]) => Number(e.dataset.frames) > n",
                               arg=[viewer, frames], timeout=30_000)
        after = picture(stage)
        half = before.shape[1] // 2
        for side in (slice(0, half), slice(half, None)):  # dragged on the left: both turn
            assert np.abs(after[:, side] - before[:, side]).mean() > 0.5
    assert log.errors == []


@needs_chromium
def test_many_viewers_all_draw_and_give_back_their_contexts(tmp_path):
    """More viewers than WebGL contexts kept live: each draws; one far away sleeps, then wakes."""
    import trimesh

    from benchmarks.figures.html_page import write_html
    from benchmarks.figures.viewer import viewer_html

    sphere = trimesh.creation.icosphere(subdivisions=2)
    body = "".join(
        viewer_html(f"scene-{k}", f"sphere {k}", scene_data(sphere.vertices, sphere.faces, [
            ViewerMap("x", sphere.vertices[:, 0]), ViewerMap("y", sphere.vertices[:, 1] * k)]))
        for k in range(1, 9))
    page_path = write_html(tmp_path / "many.html", "many", body, viewers=True)
    with browser_page() as (page, log):
        page.goto(page_path.as_uri())
        check_viewers(page)  # scrolls through all eight
        first = page.query_selector(".pcsal-viewer")
        assert first.query_selector("img.pv-canvas")  # asleep: a still of its last frame
        frames = int(first.get_attribute("data-frames"))
        first.scroll_into_view_if_needed()
        page.wait_for_function("([e, n]) => Number(e.dataset.frames) > n",
                               arg=[first, frames], timeout=30_000)
        assert first.query_selector("canvas.pv-canvas")
        assert_drawn(picture(first.query_selector(".pv-stage")))
    assert log.errors == []
    assert log.remote_requests == []
