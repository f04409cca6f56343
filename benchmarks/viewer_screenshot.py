"""Save a screenshot of the viewer while I-RRT* plans on the default scene: docs/viewer.png.

Needs Debian's Chromium and Playwright (the test extras). Run: ``python benchmarks/viewer_screenshot.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from oirrt3d.viewer import ViewerApp

OUT = Path(__file__).resolve().parent.parent / "docs" / "viewer.png"
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking", "--no-first-run"]


def main() -> None:
    app = ViewerApp("default", port=0)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 850})
            page.goto(app.url)
            # Ready when the server's session has opened its scene and the page shows the GUI and
            # the 3-D view (the page has other canvases: take the three.js one).
            while not app.sessions:
                time.sleep(0.1)
            session = next(iter(app.sessions.values()))
            session.ready.wait(120)
            page.get_by_role("button", name="Plan", exact=True).wait_for(state="visible", timeout=120000)
            page.locator('canvas[data-engine^="three.js"]').wait_for(state="visible", timeout=120000)
            page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")
            session.controls.planner_pick.value, session.controls.time_limit.value = "GB OI-RRT*", "20"
            session.show_ellipsoid.value = True
            page.get_by_role("button", name="Plan", exact=True).click()
            time.sleep(6.0)  # mid-run
            page.screenshot(path=str(OUT))
            session.stop()
            browser.close()
    finally:
        app.stop()
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
