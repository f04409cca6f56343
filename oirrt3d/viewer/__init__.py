"""The oirrt3d browser viewer (viser): live planning sessions, one per browser tab.

Start it with ``oirrt3d view SCENE`` or::

    from oirrt3d.viewer import ViewerApp
    app = ViewerApp("forest", port=8080)
    app.url   # http://127.0.0.1:8080/?token=...: open this address, token included
"""

from oirrt3d.viewer.app import Replay, Session, ViewerApp

__all__ = ["Replay", "Session", "ViewerApp"]
