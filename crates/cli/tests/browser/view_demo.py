"""Drives `voltrack view --demo` in headless Chromium as a user would.

Usage: view_demo.py URL TARGETS_JSON OUT_DIR

TARGETS_JSON gives the demo calibration's vertices ({"shoulder": [a, b],
"elbow": [a, b]}). The script loads the page, checks the mesh is drawn,
scrubs, picks the shoulder's pair by clicking (a on the front, orbit half a
turn by dragging, b on the back), lets "suggest" pick the elbow's pair from
one click, saves, and prints what it saw as one JSON line.
"""

import json
import sys

from playwright.sync_api import sync_playwright

url, targets, out_dir = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]

# Luminance spread and share of pixels off the background, read from the WebGL canvas.
PIXEL_STATS = """() => {
  const src = document.querySelector('#view canvas');
  const c = document.createElement('canvas');
  c.width = src.width; c.height = src.height;
  const g = c.getContext('2d');
  g.drawImage(src, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  const bg = [d[0], d[1], d[2]];
  let n = 0, sum = 0, sum2 = 0, off = 0;
  for (let i = 0; i < d.length; i += 16) {
    const l = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
    sum += l; sum2 += l * l; n++;
    if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 30) off++;
  }
  const mean = sum / n;
  return { std: Math.sqrt(sum2 / n - mean * mean), offBackground: off / n };
}"""


def click_vertex(page, vertex):
    x, y = page.evaluate("(v) => window.voltrack.screenOf(v)", vertex)
    page.mouse.click(x, y)
    return [x, y]


def selected_entry(page, name):
    return page.evaluate(
        "(n) => window.voltrack.cal.joints.find((j) => j.name === n)", name
    )


with sync_playwright() as p:
    browser = p.chromium.launch(
        executable_path="/usr/bin/chromium",
        headless=True,
        args=["--headless=new", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
    )
    page = browser.new_page(viewport={"width": 1000, "height": 640})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_function("window.voltrack && (window.voltrack.ready || window.voltrack.error)", timeout=60000)
    page.wait_for_timeout(300)
    seen = {"first": page.evaluate(PIXEL_STATS)}
    page.screenshot(path=f"{out_dir}/frame0.png")

    # Scrub: the slider, as a user drags it.
    page.locator("#frame").fill("40")
    page.wait_for_function("window.voltrack.shown === 40", timeout=30000)
    page.wait_for_timeout(200)
    seen["scrubbed"] = page.evaluate(PIXEL_STATS)
    seen["frame_text"] = page.locator("#frameinfo").inner_text()
    page.screenshot(path=f"{out_dir}/frame40.png")

    # The shoulder: a on the front, half a turn round by dragging, b on the back.
    page.locator("#typed").fill("shoulder")
    page.locator("#add").click()
    page.locator("#pickA").click()
    page.wait_for_function("window.voltrack.shown === 0")
    page.wait_for_timeout(200)
    clicked_a = click_vertex(page, targets["shoulder"][0])
    page.wait_for_function("window.voltrack.mode === 'pickB'")
    box = page.locator("#view canvas").bounding_box()
    x0, y0 = box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.15
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(x0 + box["height"] / 2, y0, steps=12)
    page.mouse.up()
    page.wait_for_timeout(200)
    click_vertex(page, targets["shoulder"][1])
    page.wait_for_function("window.voltrack.mode === null")
    seen["shoulder"] = selected_entry(page, "shoulder")

    # The elbow: its parent follows from the list; "suggest" from one click on the limb.
    page.locator("#typed").fill("elbow")
    page.locator("#add").click()
    page.locator("#suggest").click()
    page.wait_for_timeout(200)
    click_vertex(page, targets["elbow"][1])
    page.wait_for_function("window.voltrack.mode === null", timeout=60000)
    seen["elbow"] = selected_entry(page, "elbow")
    page.wait_for_timeout(200)
    page.screenshot(path=f"{out_dir}/picked.png")

    page.locator("#save").click()
    page.wait_for_function("window.voltrack.lastSave !== undefined", timeout=30000)
    seen["save"] = page.evaluate("window.voltrack.lastSave")
    seen["message"] = page.locator("#calmsg").inner_text()
    seen["errors"] = errors + ([page.evaluate("window.voltrack.error")] if page.evaluate("window.voltrack.error") else [])
    browser.close()

print(json.dumps(seen))
