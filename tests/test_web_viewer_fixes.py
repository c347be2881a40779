"""The viewer defects of issue 15, each checked where it showed: the colours a browser draws against
the legend's, the tab and the re-picked first entry that did not switch the 3-D view, the colour bar,
axis triad, view buttons and extreme markers, and ``sledyne view`` on a missing, file or corrupt
archive. The browser checks share one viewer on the thesis study and one headless Chromium page."""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import numpy as np
import pytest
from web_support import run_study, session_on_server, skip_client_build, thesis_spec

from web import colormap, headless
from web.backend.base import BackendError
from web.backend.local import LocalBackend
from web.surfaces import display_linear, displayed, element_fringe, line_colors, unlit_glb

# A fringe pixel may differ from the legend's colour by this much per channel (0–255): the rounding
# of sRGB encoding and of ACES in the GPU's float precision (software WebGL: SwiftShader).
TOLERANCE = 4
VIEWPORT = {"width": 1100, "height": 760}


# ---- colours (no browser)


def test_the_vertex_colours_sent_are_the_legends_after_the_browsers_tone_mapping():
    rgb = colormap.colors(np.linspace(0.0, 1.0, 257), 0.0, 1.0)
    shown = np.round(255 * displayed(display_linear(rgb)))
    assert np.abs(shown - rgb).max() <= 1
    # What the browser drew before: the sRGB bytes taken as linear, ACES-tone-mapped (issue 15: the
    # legend's low end (70, 95, 226) drew as (167, 176, 221) — the model gives (165, 180, 221)).
    before = np.round(255 * displayed(rgb / 255.0))
    assert np.abs(before - rgb).max() > 60
    # Greys (element outlines, the undeformed shape) come out exact through 8-bit line colours too.
    assert np.abs(np.round(255 * displayed(line_colors((185, 185, 185)) / 255.0)) - 185).max() <= 1


def test_the_glb_carries_the_corrected_colours_as_float_color_0():
    xyz = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    face_rgb = np.array([[70, 95, 226], [200, 40, 20]], dtype=np.uint8)
    tree, binary = _glb(unlit_glb(element_fringe(xyz, np.array([[0, 1, 2], [0, 2, 3]]), face_rgb)))
    primitive = tree["meshes"][0]["primitives"][0]
    color = tree["accessors"][primitive["attributes"]["COLOR_0"]]
    assert color["componentType"] == 5126 and color["type"] == "VEC3"  # float
    assert "KHR_materials_unlit" in tree["materials"][0]["extensions"]
    view = tree["bufferViews"][color["bufferView"]]
    values = np.frombuffer(binary, np.float32, 3 * color["count"], view["byteOffset"]).reshape(-1, 3)
    assert np.allclose(np.round(255 * displayed(values)), np.repeat(face_rgb, 3, axis=0), atol=1)


def test_the_colour_bar_is_stamped_into_an_exported_png():
    from PIL import Image

    bar = colormap.ColorBar("strain-energy density", 0.0, 7.07, "in·lbf/in³", "red: ≥ 7.07")
    image = np.asarray(colormap.stamp(Image.new("RGB", (800, 500), (0, 0, 0)), bar))
    bottom = image[380:, :400].reshape(-1, 3)
    for end in colormap.colors(np.array([0.0, 1.0]), 0.0, 1.0):
        assert (np.abs(bottom.astype(int) - end).max(axis=1) <= 2).sum() > 20
    assert bar.labels() == ["0", "1.77", "3.54", "5.3", "7.07"]
    assert colormap.ColorBar("x", -1e-9, 0.0, ticks=2).labels()[1] == "0"  # never "-0"


# ---- sledyne view on a missing path, a file, a corrupt archive


def _view(argv, capsys):
    from cli.main import main

    code = main(["view", *argv, "--port", "0"])
    out = capsys.readouterr()
    return code, out.out + out.err


def test_view_refuses_a_missing_data_directory_without_creating_it(tmp_path, capsys):
    missing = tmp_path / "no-such-archive"
    code, text = _view(["--data", str(missing)], capsys)
    assert code == 2
    assert "no such directory" in text and str(missing) in text
    assert "Traceback" not in text
    assert not missing.exists()


def test_view_refuses_a_file_as_data_directory(tmp_path, capsys):
    path = tmp_path / "study.yaml"
    path.write_text("name: x\n")
    code, text = _view(["--data", str(path)], capsys)
    assert code == 2
    assert "is a file, not an archive directory" in text
    assert "Traceback" not in text


@pytest.fixture
def corrupt_archive(tmp_path) -> Path:
    data = tmp_path / "corrupt"
    data.mkdir()
    (data / "archive.sqlite3").write_bytes(b"this is not a database\n" * 200)
    return data


def test_a_corrupt_archive_is_a_backend_error_the_panels_show(corrupt_archive):
    backend = LocalBackend(corrupt_archive)
    with pytest.raises(BackendError, match=r"cannot open the archive in .*corrupt: .*not a database"):
        backend.list_models()
    with session_on_server(backend) as session:
        model = session.panels["Model"]
        assert "cannot open the archive" in model.status.content
        assert model.models.dropdown.value != "(loading…)"
        assert "cannot open the archive" in session.panels["Study"].status.content


# ---- in the browser

needs_chromium = pytest.mark.skipif(
    not Path(headless.CHROMIUM).exists(), reason=f"no Chromium at {headless.CHROMIUM} (Debian's chromium)"
)


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    from web.app import Viewer

    skip_client_build()
    data = tmp_path_factory.mktemp("fixes-archive")
    run_study(data, thesis_spec())
    v = Viewer(LocalBackend(data), port=0, verbose=False)
    yield v
    v.stop()


@pytest.fixture(scope="module")
def browser():
    with headless.chromium() as b:
        yield b


@pytest.fixture(scope="module")
def page(viewer, browser):
    p = headless.open_viewer(browser, viewer.url, viewport=VIEWPORT)
    headless.wait_for_node(p, "/model/structure")
    headless.dismiss_webgl_notice(p)
    yield p
    p.close()


@pytest.fixture(scope="module")
def session(viewer, page):
    assert headless.wait_until(lambda: len(viewer.sessions) == 1)
    return next(iter(viewer.sessions.values()))


@needs_chromium
@pytest.mark.browser
def test_opening_the_modes_tab_shows_the_mode_and_the_first_mode_can_be_picked_again(page, session):
    modes = session.panels["Modes"]
    assert session.layer_name == "Model"
    assert modes.play.label == "Play"  # not "Pause" while nothing plays
    headless.open_tab(page, "Modes")
    assert headless.wait_until(lambda: session.layer_name == "Mode shape", timeout_s=20)
    headless.wait_for_node(page, "/modes/shape/f00/surface")
    assert headless.wait_until(lambda: headless.node_visible(page, "/modes"), timeout_s=10)
    assert modes.play.label == "Pause"
    # Extremes marked on every frame.
    assert session.scene.get_handle_by_name("/modes/shape/f00/max").text.startswith("▲ max |u|")
    assert session.scene.get_handle_by_name("/modes/shape/f00/min") is not None
    # The 3-D view switched away, then mode 1 — already the dropdown's value — picked again.
    headless.choose(page, "3-D view", "Model")
    assert headless.wait_until(lambda: session.layer_name == "Model", timeout_s=10)
    assert modes.play.label == "Play"
    first = modes.choice.options[0]
    assert modes.choice.value == first
    headless.choose(page, "Mode", first)
    assert headless.wait_until(lambda: session.layer_name == "Mode shape", timeout_s=10)
    headless.open_tab(page, "Model")
    assert headless.wait_until(lambda: session.layer_name == "Model", timeout_s=10)


@needs_chromium
@pytest.mark.browser
def test_opening_the_deformation_tab_shows_the_shape_and_peak_at_f1_can_be_picked_again(page, session):
    panel = session.panels["Deformation"]
    assert headless.wait_until(lambda: panel.fringe is not None, timeout_s=60)
    headless.open_tab(page, "Deformation")
    assert headless.wait_until(lambda: session.layer_name == "Deformed shape", timeout_s=20)
    headless.choose(page, "3-D view", "Model")
    assert headless.wait_until(lambda: session.layer_name == "Model", timeout_s=10)
    first = panel.case.options[0]
    assert first.startswith("peak at F1") and panel.case.value == first
    headless.choose(page, "Load case", first)
    assert headless.wait_until(lambda: session.layer_name == "Deformed shape", timeout_s=10)
    # The layer is named before its meshes are added (seen once: the max shape not there yet).
    shapes = [f"/deformation/shape/{tag}" for tag in ("max", "min")]
    assert headless.wait_until(
        lambda: all(session.scene.get_handle_by_name(n) is not None for n in shapes), timeout_s=10
    )


@needs_chromium
@pytest.mark.browser
def test_the_deformed_shape_draws_the_legends_colours(page, session):
    """Pixels of panels with a known value (found by casting each pixel's ray at the drawn mesh)
    against the legend's colour for that value."""
    panel = session.panels["Deformation"]
    if session.layer_name != "Deformed shape":
        headless.open_tab(page, "Deformation")
        assert headless.wait_until(lambda: session.layer_name == "Deformed shape", timeout_s=20)
    headless.press(page, "Top")  # the panels face the camera
    page.wait_for_timeout(2500)
    canvas = page.locator("canvas").first.bounding_box()
    width, height = int(canvas["width"]), int(canvas["height"])
    png = page.screenshot(clip={"x": canvas["x"], "y": canvas["y"], "width": width, "height": height})
    pixels = _rgb(png)
    corners, face_rgb = panel.fringe  # (T, 3, 3) the drawn triangles, (T, 3) the legend's colour of each
    camera = session.target.camera
    rays = _rays(camera, width, height, step=6)
    hits = {}
    for (u, v), direction in rays.items():
        hits[u, v] = _first_hit(np.asarray(camera.position, dtype=float), direction, corners)
    checked, close, errors = 0, 0, []
    worst = None
    for (u, v), tri in hits.items():
        # Interior pixels only: the same triangle's element under the pixel's neighbours, no edge, no label.
        if tri is None or any(hits.get((u + du, v + dv), -1) != tri for du, dv in ((6, 0), (-6, 0), (0, 6), (0, -6))):
            continue
        checked += 1
        error = int(np.abs(pixels[v, u].astype(int) - face_rgb[tri].astype(int)).max())
        close += error <= TOLERANCE
        errors.append(error)
        if worst is None or error > worst[0]:
            worst = (error, tuple(pixels[v, u]), tuple(face_rgb[tri]))
    assert checked >= 100, checked
    # Labels, markers and the triad cover some interior pixels (dark, far off): most must match.
    assert close >= 0.8 * checked, (close, checked, worst)
    assert np.median(errors) <= 1, np.percentile(errors, [50, 80, 90])
    lowest = colormap.colors(np.zeros(1), 0.0, 1.0)[0]
    low = [(u, v) for (u, v), t in hits.items() if t is not None and tuple(face_rgb[t]) == tuple(lowest)]
    if low:
        sample = pixels[low[len(low) // 2][1], low[len(low) // 2][0]]
        print(f"a zero-energy panel: drawn {tuple(int(c) for c in sample)}, legend {tuple(int(c) for c in lowest)}")


@needs_chromium
@pytest.mark.browser
def test_colour_bar_over_the_view_triad_view_buttons_and_the_png(page, session):
    # The strain-energy legend is the deformed shape's: shown here, not left to an earlier test (run
    # alone, or after another test on its xdist worker, the page showed the model without it).
    assert headless.wait_until(lambda: session.panels["Deformation"].fringe is not None, timeout_s=60)
    headless.open_tab(page, "Deformation")
    assert headless.wait_until(lambda: session.layer_name == "Deformed shape", timeout_s=20)
    bar = page.locator("div[style*='position:fixed']").filter(has_text="strain-energy density").first
    bar.wait_for(timeout=10_000)
    box, canvas = bar.bounding_box(), page.locator("canvas").first.bounding_box()
    assert box["x"] + box["width"] <= canvas["x"] + canvas["width"]  # over the 3-D view, not the panel
    assert "in·lbf/in³" in bar.inner_text()
    for axis in "xyz":
        assert headless.drawn_objects(page, f"/triad/{axis}") >= 1
    g = session.geometry
    headless.press(page, "Front")
    assert headless.wait_until(
        lambda: np.asarray(session.target.camera.position)[0] > g.xyz[:, 0].max() + 0.5 * g.size, timeout_s=10
    )
    headless.press(page, "Top")
    assert headless.wait_until(
        lambda: np.asarray(session.target.camera.position)[2] > g.xyz[:, 2].max() + 0.5 * g.size, timeout_s=10
    )
    image = _rgb(session.screenshot_png())
    corner = image[-140:, :400].reshape(-1, 3).astype(int)
    for end in colormap.colors(np.array([0.0, 1.0]), 0.0, 1.0):
        assert (np.abs(corner - end).max(axis=1) <= 2).sum() > 20  # the stamped ramp's two ends


@needs_chromium
@pytest.mark.browser
def test_the_page_says_why_a_corrupt_archive_cannot_be_opened(browser, corrupt_archive, capsys):
    from web.app import Viewer

    skip_client_build()
    v = Viewer(LocalBackend(corrupt_archive), port=0, verbose=False)
    try:
        assert "cannot open the archive" in capsys.readouterr().err
        p = headless.open_viewer(browser, v.url, viewport=VIEWPORT)
        p.get_by_text("cannot open the archive").first.wait_for(timeout=30_000)
        assert "Traceback" not in p.inner_text("body")
        p.close()
    finally:
        v.stop()


# ---- helpers


def _glb(data: bytes) -> tuple[dict, bytes]:
    length, _ = struct.unpack_from("<II", data, 12)
    tree = json.loads(data[20 : 20 + length])
    (blob_length,) = struct.unpack_from("<I", data, 20 + length)
    return tree, data[28 + length : 28 + length + blob_length]


def _rgb(png: bytes) -> np.ndarray:
    from PIL import Image

    image = Image.open(io.BytesIO(png))
    if image.mode == "RGBA":
        image = Image.alpha_composite(Image.new("RGBA", image.size, (255, 255, 255, 255)), image)
    return np.asarray(image.convert("RGB"))


def _rays(camera, width: int, height: int, *, step: int) -> dict[tuple[int, int], np.ndarray]:
    """World directions of the pixels (every ``step``-th) of a viser camera (OpenCV axes: x right,
    y down, z forward; ``fov`` vertical)."""
    import viser.transforms as tf

    rotation = tf.SO3(np.asarray(camera.wxyz, dtype=float)).as_matrix()
    f = 0.5 * height / np.tan(0.5 * float(camera.fov))
    out = {}
    for v in range(step // 2, height, step):
        for u in range(step // 2, width, step):
            d = rotation @ np.array([(u + 0.5 - 0.5 * width) / f, (v + 0.5 - 0.5 * height) / f, 1.0])
            out[u, v] = d / np.linalg.norm(d)
    return out


def _first_hit(origin: np.ndarray, direction: np.ndarray, corners: np.ndarray) -> int | None:
    """The nearest triangle (index into ``corners`` (T, 3, 3)) the ray hits (Möller–Trumbore)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    if not hit.any():
        return None
    return int(np.flatnonzero(hit)[np.argmin(t[hit])])
