"""A real browser renders assembly.html: headless Chromium's screenshot shows the BOM and every step's drawing.

Needs Debian's ``chromium`` (``.ci/run`` installs it); without it the test
skips, except under ``CI=true``, where it fails. Chromium runs with a fresh
profile and no network features (the page needs none). The layout of the
page's BOM rows and drawings comes from the same page with a measuring
script added (a copy in the test's folder, ``--dump-dom``); the screenshot is
of the page as fabgen writes it, at the same window width.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from fabgen.pipeline import build

from conftest import SECOND
from optional import missing

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--hide-scrollbars")
WIDTH = 1200
MEASURE = """<script>
addEventListener("load", () => {
  const box = e => { const r = e.getBoundingClientRect();
    return [r.left + scrollX, r.top + scrollY, r.width, r.height]; };
  const out = {height: document.documentElement.scrollHeight,
               rows: [...document.querySelectorAll("tr.bom-row")].map(box),
               drawings: [...document.querySelectorAll("svg[data-drawing]")].map(
                 e => [e.dataset.drawing, ...box(e)])};
  const pre = document.createElement("pre"); pre.id = "layout"; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        missing("chromium not installed (apt-get install chromium); assembly.html was not rendered")
    return path


def run(url: str, profile, *extra: str) -> str:
    done = subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", *extra, url],
                          capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    chromium()
    work = tmp_path_factory.mktemp("browser")
    folder = build(SECOND, work / "out", report=False).out_dir / "sixth"
    page = folder / "assembly.html"
    measured = work / "measured.html"
    measured.write_text(page.read_text().replace("</body>", MEASURE + "</body>"))
    dom = run(measured.as_uri(), work / "profile-measure", f"--window-size={WIDTH},1000", "--dump-dom")
    layout = json.loads(re.search(r'<pre id="layout">(.*?)</pre>', dom, re.S).group(1))
    shot = work / "assembly.png"
    run(page.as_uri(), work / "profile-shot", f"--window-size={WIDTH},{layout['height']}",
        f"--screenshot={shot}")
    from PIL import Image

    image = np.asarray(Image.open(shot).convert("RGB"), dtype=np.int16)
    manifest = json.loads((folder / "manifest.json").read_text())
    print(f"\nscreenshot {shot} ({image.shape[1]} x {image.shape[0]})")
    return image, layout, manifest


def _crop(image, box):
    x, y, w, h = (int(round(v)) for v in box)
    return image[max(y, 0): y + h, max(x, 0): x + w]


def test_the_page_renders_and_is_not_blank(rendered):
    image, layout, _ = rendered
    assert image.shape[0] == layout["height"] and image.shape[1] == WIDTH
    assert image.std() > 20  # not one colour
    assert len(np.unique(image.reshape(-1, 3) // 16, axis=0)) > 30  # text, drawings, table lines


def test_every_bom_row_is_on_the_page_with_its_text(rendered):
    image, layout, manifest = rendered
    assert len(layout["rows"]) == len(manifest["bom"]) > 15
    for box in layout["rows"]:
        row = _crop(image, box)
        assert row.size and np.count_nonzero(row.max(axis=2) < 100) > 30, box  # dark text in the row


def test_every_steps_drawing_is_drawn(rendered):
    image, layout, manifest = rendered
    names = [d[0] for d in layout["drawings"]]
    assert names == [s["drawing"] for s in manifest["assembly"]]
    abs_fill, tpu_fill = np.array([0xdf, 0xe5, 0xec]), np.array([0xff, 0xb3, 0x6b])
    for name, *box in layout["drawings"]:
        assert box[2] > 100 and box[3] > 50, name  # laid out at a size one can see
        region = _crop(image, box).reshape(-1, 3)
        painted = np.count_nonzero(np.abs(region - 255).sum(axis=1) > 30)
        assert painted > 0.02 * len(region), name
        near = lambda colour: np.count_nonzero(np.abs(region - colour).sum(axis=1) < 12)  # noqa: E731
        assert near(abs_fill) + near(tpu_fill) > 200, name  # the parts' fills, from the meshes
