"""Screenshots of a running `voltrack view`, for the README.

Usage: screenshot.py URL OUT.png [--frame N] [--select JOINT] [--pick] [--size WxH]

Loads the page in Debian's Chromium (Playwright, software WebGL), shows frame
N, optionally selects a calibration joint and enters "pick a", and saves the
screenshot.
"""

import argparse

from playwright.sync_api import sync_playwright

parser = argparse.ArgumentParser()
parser.add_argument("url")
parser.add_argument("out")
parser.add_argument("--frame", type=int, default=0)
parser.add_argument("--select")
parser.add_argument("--pick", action="store_true")
parser.add_argument("--size", default="1400x820")
args = parser.parse_args()
width, height = (int(v) for v in args.size.split("x"))

with sync_playwright() as p:
    browser = p.chromium.launch(
        executable_path="/usr/bin/chromium",
        headless=True,
        args=["--headless=new", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
    )
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(args.url)
    page.wait_for_function("window.voltrack && (window.voltrack.ready || window.voltrack.error)", timeout=120000)
    if args.select:
        page.locator(f'#joints li[data-joint="{args.select}"]').click()
    if args.pick:
        page.locator("#pickA").click()
    page.evaluate("(f) => window.voltrack.setFrame(f)", args.frame)
    page.wait_for_function("(f) => window.voltrack.shown === f", arg=args.frame, timeout=60000)
    page.wait_for_timeout(500)
    page.screenshot(path=args.out)
    browser.close()
