"""The viewer's poke panel: frames/s of the WebGL2 warp, ``python benchmarks/bench_viewer.py``.

Serves a 1280x720 mode file with 10 modes (and the 480x270 demo plate's 3) to headless chromium
(Debian's package; WebGL2 there is SwiftShader, a CPU renderer, as on a machine without a GPU),
holds a pull on the object, and reports:

* the page's own frame rate (requestAnimationFrame, capped by the display's 60 Hz),
* the cost of one frame drawn back to back (displacement + warp, finished with a 1-pixel read),
* the baseline in the same run: the batch renderer's D(t) + forward warp of the same frame on the CPU.

``--screenshots DIR`` also writes viewer-spectrum.png and viewer-poke.png of the demo into DIR.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import threading
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_viewer import BROWSER_ARGS  # noqa: E402

from vfxmodal.app.viewer import open_session, serve  # noqa: E402
from vfxmodal.io.modefile import write_modes  # noqa: E402
from vfxmodal.io.synthetic_plates import write_sequence  # noqa: E402
from vfxmodal.math.synthesis import ModalBasis, forward_warp  # noqa: E402
from vfxmodal.math.synthetic import bar_scene, demo_scene  # noqa: E402
from vfxmodal.values import Mode, ModeSet  # noqa: E402


def start(session) -> str:
    box, ready = {}, threading.Event()
    threading.Thread(
        target=serve,
        args=(session,),
        kwargs={"open_browser": False, "ready": lambda u: (box.setdefault("u", u), ready.set())},
        daemon=True,
    ).start()
    ready.wait(60)
    return box["u"]


def big_modes(folder: Path, count: int = 10) -> Path:
    scene = bar_scene(
        width=1280, height=720, frames=2, modes=[(2.5, 0.02, 8), (6.5, 0.015, 4), (11, 0.01, 2), (17, 0.01, 1)]
    )
    pattern = write_sequence(folder / "plate", scene)
    modes = []
    for k in range(count):
        shape = scene.shapes[k % len(scene.shapes)].astype(np.complex64) * np.exp(1j * 0.7 * k)
        modes.append(Mode(2.0 + 2.0 * k, 0.01, shape.astype(np.complex64)))
    path = folder / "modes720.exr"
    write_modes(path, ModeSet(modes, Fraction(60), attributes={"vfxmodal/plate": pattern}))
    return path


def page_rates(browser, url: str, point: tuple[float, float], seconds: float = 5.0) -> dict:
    page = browser.new_page(viewport={"width": 1600, "height": 1100})
    page.goto(url)
    page.wait_for_function("window.vfx && window.vfx.ready", timeout=60000)
    x, y = point
    page.evaluate(f"window.vfx.control.pointer = {{start: [{x}, {y}], now: [{x}, {y + 10}], shift: false, pull: null}}")
    page.wait_for_timeout(1500)
    t0, n0 = page.evaluate("[performance.now(), window.vfx.poke.drawn]")
    page.wait_for_timeout(seconds * 1000)
    t1, n1 = page.evaluate("[performance.now(), window.vfx.poke.drawn]")
    live = (n1 - n0) / (t1 - t0) * 1000
    per_frame = page.evaluate(
        """() => { const p = window.vfx.poke, c = window.vfx.control.shown, gl = p.gl, px = new Uint8Array(4);
        const one = () => { p.draw(c); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px); };
        one(); const t = performance.now(); for (let i = 0; i < 20; i++) one();
        return (performance.now() - t) / 20; }"""
    )
    renderer = page.evaluate("window.vfx.poke.renderer")
    page.close()
    return {"live_fps": live, "ms_per_frame": per_frame, "renderer": renderer}


def cpu_frame_ms(modes_path: Path, rest: np.ndarray, repeat: int = 5) -> float:
    from vfxmodal.io.modefile import read_modes

    basis = ModalBasis(read_modes(modes_path))
    q = np.full(basis.count, 3.0, np.complex64) * np.exp(1j * np.arange(basis.count))
    forward_warp(rest, basis.displacement(q))
    t = time.perf_counter()
    for _ in range(repeat):
        forward_warp(rest, basis.displacement(q))
    return (time.perf_counter() - t) / repeat * 1000


def screenshots(browser, url: str, out: Path) -> None:
    page = browser.new_page(viewport={"width": 1500, "height": 900})
    page.goto(url)
    page.wait_for_function("window.vfx && window.vfx.ready", timeout=60000)
    page.evaluate("window.vfx.showFrequency(6.5)")
    page.wait_for_timeout(500)
    page.locator("#spectrum-panel").screenshot(path=str(out / "viewer-spectrum.png"))
    box = page.locator("#poke").bounding_box()
    sx, sy = box["width"] / 480, box["height"] / 270
    page.mouse.move(box["x"] + 420 * sx, box["y"] + 135 * sy)
    page.mouse.down()
    for i in range(1, 13):
        page.mouse.move(box["x"] + (420 - i) * sx, box["y"] + (135 + i) * sy)
        page.wait_for_timeout(30)
    page.wait_for_timeout(1200)
    page.locator("#poke-panel").screenshot(path=str(out / "viewer-poke.png"))
    page.mouse.up()
    page.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--screenshots", metavar="DIR", help="also write the docs' screenshots into DIR")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("bench_viewer: needs Debian's chromium (apt-get install -y chromium)")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        tmp = Path(tmp)
        browser = p.chromium.launch(executable_path=chromium, args=BROWSER_ARGS)
        demo = write_sequence(tmp / "demo" / "plate", demo_scene())
        demo_session = open_session(
            demo,
            fps=60,
            mask=str(tmp / "demo" / "plate" / "mask.png"),
            output=str(tmp / "demo" / "modes.exr"),
            cache_dir=str(tmp / "cache"),
        )
        demo_url = start(demo_session)
        big = big_modes(tmp)
        big_url = start(open_session(str(big)))
        rows = []
        for name, url, point, modes, size in (
            ("demo 480x270, 3 modes", demo_url, (420, 135), demo_session.modes_path, (270, 480)),
            ("1280x720, 10 modes", big_url, (1100, 360), big, (720, 1280)),
        ):
            if name.startswith("demo"):
                demo_session.save(demo_session.selected)
            r = page_rates(browser, url, point)
            rest = np.random.default_rng(0).random((*size, 4), np.float32)
            cpu = cpu_frame_ms(modes, rest)
            rows.append((name, r, cpu))
        print(f"renderer: {rows[0][1]['renderer']}")
        print(f"{'':24} {'page fps':>9} {'page ms/frame':>14} {'CPU batch ms/frame':>19} {'CPU/page':>9}")
        for name, r, cpu in rows:
            print(
                f"{name:24} {r['live_fps']:9.1f} {r['ms_per_frame']:14.1f} {cpu:19.1f} {cpu / r['ms_per_frame']:9.2f}"
            )
        if args.screenshots:
            out = Path(args.screenshots)
            out.mkdir(parents=True, exist_ok=True)
            screenshots(browser, demo_url, out)
            print(f"wrote {out / 'viewer-spectrum.png'} and {out / 'viewer-poke.png'}")
        browser.close()


if __name__ == "__main__":
    main()
