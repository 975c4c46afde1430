"""`vfxmodal view` in a real browser: Playwright driving Debian's chromium headless.

The browser is the system package (``apt-get install -y chromium``, done by .ci/run): these tests skip
with the reason where it is missing, and fail in CI (``CI`` set), where its absence is a broken setup.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: Chromium's flags for a closed network and no GPU: WebGL2 falls back to SwiftShader (software)
BROWSER_ARGS = [
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]


def _need(module: str):
    try:
        return __import__(module)
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail(f"{module} is not installed in CI (the test extra has it)")
        pytest.skip(f"{module} is not installed (pip install -e '.[test]')")


@pytest.fixture(scope="module")
def browser():
    _need("playwright")
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed in CI: .ci/run installs it with apt-get install -y chromium")
        pytest.skip("the system chromium is not installed (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
        yield b
        b.close()


def _serve(session):
    from vfxmodal.app.viewer import serve

    ready = threading.Event()
    box = {}

    def go(url):
        box["url"] = url
        ready.set()

    threading.Thread(target=serve, args=(session,), kwargs={"open_browser": False, "ready": go}, daemon=True).start()
    assert ready.wait(30), "the viewer did not start"
    return box["url"]


@pytest.fixture(scope="module")
def viewer(demo_plate, view_cache):
    _need("aiohttp")
    from vfxmodal.app.viewer import open_session

    folder, pattern, _ = demo_plate
    session = open_session(
        pattern, fps=60, mask=str(folder / "plate" / "mask.png"), output=str(folder / "modes.exr"), cache_dir=view_cache
    )
    return session, _serve(session)


@pytest.fixture
def page(browser, viewer):
    pg = browser.new_page(viewport={"width": 1500, "height": 1000})
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(viewer[1])
    pg.wait_for_function("window.vfx && window.vfx.ready", timeout=30000)
    yield pg
    pg.close()
    assert not errors, errors


def _get(url: str) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(url) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a.ravel() - a.mean(), b.ravel() - b.mean()
    return float(a @ b / np.sqrt((a @ a) * (b @ b)))


_PREVIEW = "window.vfx.V.modes.get(window.vfx.V.preview)"


def test_webgl2_renders(page):
    assert page.evaluate("window.vfx.poke.ok"), page.evaluate("document.getElementById('renderer').textContent")


def test_clicking_the_spectrum_shows_the_mode_files_shape(page, viewer):
    """A click at 6.5 Hz shows the shape of the mode file's 6.5 Hz mode (correlation ≥ 0.99)."""
    from vfxmodal.io.modefile import read_modes

    session, _ = viewer
    page.evaluate("window.vfx.saveModes()")
    modes = read_modes(session.modes_path).modes
    assert [round(m.frequency, 1) for m in modes] == [2.5, 6.5, 11.0]
    # a real click on the spectrum canvas at 6.5 Hz
    box = page.locator("#spectrum").bounding_box()
    width = page.evaluate("document.getElementById('spectrum').width")
    x0, nyq = 46, 30.0
    x = x0 + 6.5 / nyq * (width - x0 - 10)
    with page.expect_response(lambda r: "/api/mode?" in r.url):
        page.mouse.click(box["x"] + x * box["width"] / width, box["y"] + box["height"] / 2)
    page.wait_for_function(f"{_PREVIEW} && {_PREVIEW}.rec.requested.endsWith('Hz')")
    rec = page.evaluate(f"{_PREVIEW}.rec")
    assert abs(rec["frequency"] - 6.5) < 0.05
    # a standing mode: the page does not call it an operating shape
    assert rec["kind"] == "mode" and "operating" not in page.inner_text("#preview-line")
    shown = page.evaluate(
        "(() => { const c = document.getElementById('shape'), g = c.getContext('2d');"
        " return Array.from(g.getImageData(0, 0, c.width, c.height).data); })()"
    )
    shown = np.asarray(shown, np.float32).reshape(*modes[1].shape.shape[:2], 4)
    phi = modes[1].shape
    mag = np.sqrt((np.abs(phi) ** 2).sum(axis=2))
    expected = mag / mag.max()
    r = _corr(shown[..., 3] / 255, expected)
    assert r >= 0.99, f"brightness correlation {r:.4f}"  # measured 0.9999
    # and the hue is the phase of the dominant (y) component: two halves in antiphase (cyan vs red)
    strong = expected > 0.3
    phase = np.angle(phi[..., 1])
    hue_red = (shown[..., 0] > shown[..., 2])[strong]
    assert np.mean(hue_red == (np.cos(phase[strong]) > 0)) > 0.97


def test_a_drag_moves_pixels_near_it_and_not_far(page):
    page.evaluate("window.vfx.control.rebuild()")
    page.wait_for_timeout(300)
    before = np.frombuffer(base64.b64decode(page.evaluate(_PIXELS)), np.uint8).reshape(270, 480, 4).astype(float)
    box = page.locator("#poke").bounding_box()
    sx, sy = box["width"] / 480, box["height"] / 270
    page.mouse.move(box["x"] + 420 * sx, box["y"] + 135 * sy)
    page.mouse.down()
    for i in range(1, 9):
        page.mouse.move(box["x"] + 420 * sx, box["y"] + (135 + i) * sy)
        page.wait_for_timeout(30)
    page.wait_for_timeout(400)
    held = np.frombuffer(base64.b64decode(page.evaluate(_PIXELS)), np.uint8).reshape(270, 480, 4).astype(float)
    page.mouse.up()
    diff = np.abs(held - before)[..., :3].mean(axis=2)
    near = diff[115:165, 395:445].mean()
    far = max(diff[:60].mean(), diff[220:].mean(), diff[:, :40].mean())  # the background above, below, left
    assert near > 30, f"pixels near the drag changed by {near:.1f}/255 on average"  # measured 41.3
    assert far == 0, f"pixels far from it changed by {far:.2f}/255"  # measured 0: the background stands still


_PIXELS = """(() => { const px = window.vfx.poke.pixels(); let s = '';
  for (let i = 0; i < px.length; i += 8192) s += String.fromCharCode.apply(null, px.subarray(i, i + 8192));
  return btoa(s); })()"""


def test_a_recorded_take_renders_as_the_page_showed_it(page, viewer, tmp_path):
    """Record a pull and a click, save the take, render it with `vfxmodal render`: the page's frames match."""
    import OpenEXR

    from vfxmodal.app.cli import main
    from vfxmodal.math.colour import linear_to_srgb

    session, _ = viewer
    page.evaluate("window.vfx.saveModes()")
    box = page.locator("#poke").bounding_box()
    sx, sy = box["width"] / 480, box["height"] / 270
    page.click("#record")
    page.wait_for_function("window.vfx.control.recording")
    page.mouse.move(box["x"] + 410 * sx, box["y"] + 135 * sy)
    page.mouse.down()
    for i in range(1, 13):
        page.mouse.move(box["x"] + (410 - i / 3) * sx, box["y"] + (135 + i / 2) * sy)
        page.wait_for_timeout(25)
    page.wait_for_timeout(300)
    page.mouse.up()
    page.wait_for_timeout(700)
    page.mouse.click(box["x"] + 250 * sx, box["y"] + 135 * sy)  # an impulse
    page.wait_for_timeout(600)
    page.click("#record")
    take = page.evaluate("window.vfx.control.take")
    kinds = [s["kind"] for s in take["sources"]]
    assert kinds == ["pull", "impulse"], kinds
    with page.expect_response(lambda r: r.url.endswith("/api/take")):
        page.click("#save-take")
    page.wait_for_function("document.getElementById('take-info').textContent.startsWith('wrote')")
    path = session.modes_path.parent / "takes" / "take_001.yaml"
    assert path.exists()
    assert main(["-q", "render", str(path), "--cache", str(tmp_path / "cache")]) == 0
    loaded = page.evaluate(f"window.vfx.loadTake({json.dumps(str(path))})")
    n = loaded["frames"]
    assert n == take["frames"]
    pull, kick = take["sources"]
    picks = sorted({pull["at"] + 5, pull["release"] + 3, kick["at"] + 4, n - 1})
    frames = page.evaluate("([t, f]) => window.vfx.renderFrames(t, f)", [loaded, picks])
    worst = worst_outside = 99.0
    for k in picks:
        shown = np.frombuffer(base64.b64decode(frames[str(k)]), np.uint8).reshape(270, 480, 4)[..., :3] / 255.0
        exr = path.parent / "render" / "take_001" / f"take_001.{1001 + k}.exr"
        ch = OpenEXR.File(str(exr), separate_channels=True).channels()
        rgb = np.dstack([ch[c].pixels.astype(np.float32) for c in "RGB"])
        rendered = np.round(np.clip(linear_to_srgb(rgb), 0, 1) * 255) / 255
        psnr = 10 * np.log10(1 / np.mean((shown - rendered) ** 2))
        worst = min(worst, psnr)
        holes = ch["holes.A"].pixels > 0.5
        err = ((shown - rendered) ** 2).mean(axis=2)
        worst_outside = min(worst_outside, 10 * np.log10(1 / err[~holes].mean()))
    print(f"PSNR page vs render: {worst:.1f} dB, outside the holes {worst_outside:.1f} dB")
    assert worst >= 43, f"worst PSNR {worst:.1f} dB"  # measured 45.8-52 dB (inpainting: Telea vs the page's fill)
    # the warp itself is the batch forward warp (the page inverts it; same 2x2 splat coverage)
    # measured 53.6-61 dB: the take follows the mouse's timing, which the machine's load moves (53.6 and
    # 55.5 dB from the same code, 2026-12-19)
    assert worst_outside >= 52.5, f"worst PSNR outside the holes {worst_outside:.1f} dB"


def test_the_page_steps_exactly_as_simulate(page):
    """The page's transition matrices equal step_matrices (the exact discrete solution)."""
    from vfxmodal.math.simulate import step_matrices

    for f, xi, h in [(2.5, 0.02, 1 / 60), (64.0, 0.001, 1 / 24), (11.0, 0.5, 0.01), (3.0, 0.999, 1 / 30)]:
        a, _ = step_matrices(f, xi, h)
        js = page.evaluate(f"window.vfx.stepMatrix({f}, {xi}, {h})")
        np.testing.assert_allclose(np.reshape(js, (2, 2)), a, rtol=1e-9, atol=1e-12)


def test_the_page_pulls_exactly_as_simulate(page):
    """The page's pulled state (Eq. 15–17) equals simulate's, and it reads the shapes over the
    simulation's contact radius, which the server gives it."""
    from vfxmodal.math.simulate import _pulled_state
    from vfxmodal.math.synthesis import CONTACT_RADIUS

    rng = np.random.default_rng(7)
    for maximize in ("displacement", "velocity"):
        for k in (1, 3):
            c = rng.normal(size=k) + 1j * rng.normal(size=k)
            omega = 2 * np.pi * rng.uniform(1, 60, k)
            amount = float(rng.uniform(-5, 5))
            js = page.evaluate(
                "([cr, ci, a, w, m]) => Array.from(window.vfx.pulledState([cr, ci], a, w, m))",
                [c.real.tolist(), c.imag.tolist(), amount, omega.tolist(), maximize],
            )
            np.testing.assert_allclose(np.reshape(js, (k, 2)), _pulled_state(c, amount, omega, maximize), rtol=1e-9)
    assert page.evaluate("window.vfx.contactRadius()") == CONTACT_RADIUS


def test_the_page_adds_the_filmed_motion_as_the_graph_reads_it(page, viewer):
    """With "filmed motion" on, the page's coefficients at each live frame are the plate_motion of the
    selected modes (looped, at the simulation's time scale) times the gain; the server gives them as
    analysis.filmed_motion computes them."""
    from vfxmodal.analysis import filmed_motion

    session, _ = viewer
    ids = page.evaluate("window.vfx.V.selected")
    page.evaluate("window.vfx.filmed.set(true, 10)")
    q, offset = filmed_motion(session.bank, session.modeset(ids))
    c = q + offset[None]
    scale = page.evaluate("window.vfx.control.timeScale() * window.vfx.V.info.fps / window.vfx.control.fps()")
    frames = len(c)
    for n in (0, 7, 100, frames + 3):
        js = np.array(page.evaluate(f"Array.from(window.vfx.filmed.at({n}))"))[: 2 * len(ids)].reshape(-1, 2)
        p = int(np.floor(n * scale)) % frames
        np.testing.assert_allclose(js[:, 0], 10 * c[p].real, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(js[:, 1], -10 * c[p].imag, rtol=1e-5, atol=1e-6)
    assert np.abs(c.real).max() > 0.1  # the demo bar rings: there is motion to add
    page.evaluate("window.vfx.filmed.set(false)")
    assert not any(page.evaluate("Array.from(window.vfx.filmed.at(7))"))


def test_bad_requests_get_a_clear_4xx(viewer):
    session, url = viewer
    status, body = _get(url + "api/take?path=/etc/passwd")
    assert status == 403 and "outside the folders" in body["error"]
    status, body = _get(url + "api/take?path=../../../../etc/passwd")
    assert status == 403
    status, body = _get(url + "static/..%2F..%2Fviewer.py")
    assert status == 404 and "viewer.py" in body["error"]
    status, body = _get(url + "api/mode?frequency=45")
    assert status == 400 and "Nyquist" in body["error"]
    status, body = _get(url + "api/mode?frequency=abc")
    assert status == 400 and "expected a number" in body["error"]
    status, body = _get(url + "api/shape/999")
    assert status == 404 and "no such mode" in body["error"]
    status, body = _get(url + "api/motion?modes=1,x")
    assert status == 400 and "expected mode ids" in body["error"]
    status, body = _get(url + "api/motion?modes=")
    assert status == 400 and "select at least one mode" in body["error"]
    req = urllib.request.Request(url + "api/take", data=b'{"sources": [{"kind": "pull"}], "frames": 10}', method="POST")
    try:
        urllib.request.urlopen(req)
        raise AssertionError("a malformed take was accepted")
    except urllib.error.HTTPError as exc:
        assert exc.code == 400 and "sources[0].point" in json.loads(exc.read())["error"]


def test_serves_on_loopback_only(viewer):
    import socket

    session, url = viewer
    port = int(url.rsplit(":", 1)[1].strip("/"))
    addrs = {a[4][0] for a in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)} - {"127.0.0.1"}
    for addr in addrs:
        with socket.socket() as s:
            s.settimeout(1)
            assert s.connect_ex((addr, port)) != 0, f"the viewer answers on {addr}"
    assert url.startswith("http://127.0.0.1:")


def test_the_page_is_served_before_the_analysis_with_its_progress(demo_plate, view_cache):
    """The URL came only after the analysis (29 s on the demo, minutes on a long clip, a silent
    terminal). Now the page is served at once; /api/session answers 503 with the analysis's latest
    progress line until the session is ready, then the session."""
    _need("aiohttp")
    import logging

    from vfxmodal.app.viewer import open_session

    folder, pattern, _ = demo_plate
    go = threading.Event()

    def opening():
        logging.getLogger("vfxmodal").info("phase flow: 120/240 frames")
        assert go.wait(60)
        return open_session(pattern, fps=60, mask=str(folder / "plate" / "mask.png"), cache_dir=view_cache)

    vlog = logging.getLogger("vfxmodal")
    level = vlog.level
    vlog.setLevel(logging.INFO)  # as the CLI sets it (without -q)
    try:
        url = _serve(opening)
        with urllib.request.urlopen(url) as r:
            assert r.status == 200 and b"<html" in r.read().lower()  # the page itself, at once
        for _ in range(50):
            status, body = _get(url + "api/session")
            if body.get("error") != "analysing: starting the analysis":
                break
            time.sleep(0.1)
        assert status == 503 and body["progress"] and body["error"] == "analysing: phase flow: 120/240 frames"
    finally:
        vlog.setLevel(level)
    go.set()
    for _ in range(600):
        status, body = _get(url + "api/session")
        if status != 503:
            break
        time.sleep(0.1)
    assert status == 200 and body["fps"] == 60
