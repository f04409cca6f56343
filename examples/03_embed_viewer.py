"""Embed the browser viewer in your own program, and plan in it from Python.

Starts a viewer on the ``default`` scene (open the printed address in a browser: every tab is its
own session), waits for a first tab if asked, and otherwise keeps serving for ``--seconds``. The
viewer plans in its own threads, on clones of each scene's checker, so this program's thread is
free meanwhile: here it plans on the same scene itself and prints the result.

Run: ``python examples/03_embed_viewer.py [--seconds 60] [--port 8080]``.
"""

import argparse
import time
import urllib.error
import urllib.request

import oirrt3d
from oirrt3d.viewer import ViewerApp

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--seconds", type=float, default=60.0, help="how long to serve")
parser.add_argument("--port", type=int, default=8080, help="0 picks a free port")
args = parser.parse_args()

app = ViewerApp("default", port=args.port, scene_root=".")
url = app.url  # with the launch's token: a page or script without it is refused
print(f"viewer on {url} for {args.seconds:g} s")
try:
    page = urllib.request.urlopen(url, timeout=30).read()
    print(f"it serves its page ({len(page)} bytes)")
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{app.port}/", timeout=30)
    except urllib.error.HTTPError as exc:
        print(f"and refuses a request without the token (HTTP {exc.code})")
    scene = oirrt3d.load_scene("default")
    result = oirrt3d.plan(scene, time_limit=min(2.0, args.seconds), seed=0)
    print(f"meanwhile, from this thread: {result.planner} cost {result.cost:.4f}")
    time.sleep(max(0.0, args.seconds - 2.0))
finally:
    app.stop()
