"""The viewer: session logic without a browser, then end-to-end in headless Chromium."""

import os
import shutil
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest
from oracles import wait_for

from oirrt3d import load_scene
from oirrt3d.planners import PLANNERS

viser = pytest.importorskip("viser")

from oirrt3d.viewer import Replay, Session, ViewerApp  # noqa: E402
from oirrt3d.viewer.drawing import COLOURS  # noqa: E402
from oirrt3d.viewer.session import CHUNK, CheckRate, EdgeChunker, PlanningJob, edges_to_world, ellipsoid_mesh  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parent.parent / "artifacts"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_edge_chunks_are_append_only_and_bounded():
    chunker = EdgeChunker(size=100)
    rng = np.random.default_rng(0)
    sent = 0
    for _ in range(30):
        edges = rng.random((int(rng.integers(1, 40)), 2, 3))
        updates = chunker.append(edges)
        # only the hot chunk and chunks after it change; each stays within the size
        assert all(u.index >= len(chunker.chunks) - len(updates) for u in updates)
        assert all(len(u.points) <= 100 for u in updates)
        sent += sum(len(u.points) for u in updates)
    assert chunker.edges == sum(len(c) for c in chunker.chunks)
    assert all(len(c) == 100 for c in chunker.chunks[:-1])
    assert sent < 5 * chunker.edges  # traffic follows new edges, not the tree's size
    old, updates = chunker.reset(rng.random((250, 2, 3)))
    assert old > 0 and [len(u.points) for u in updates] == [100, 100, 50]
    assert CHUNK >= 1000


def test_the_check_rate_holds_between_slow_checks():
    """Reports every 0.1 s while each check takes 0.4 s (an arm near contact): the rate shown is
    the last full second's, never the 0 of a report without a new check."""
    meter = CheckRate(window=1.0)
    meter.restart(100.0)
    assert meter.update(100.0, 0) == 0.0
    assert meter.update(100.5, 1) == pytest.approx(2.0)  # the run so far
    shown = [meter.update(100.0 + t / 10, int(t / 4)) for t in range(10, 40)]
    assert all(2.0 <= rate <= 3.0 for rate in shown)  # 2.5 checks/s, counted in whole checks
    meter.restart(200.0)  # a new run starts from its own counts
    assert meter.update(200.5, 5) == pytest.approx(10.0)


def test_world_mapping_and_ellipsoid():
    scene = load_scene("ground")  # planar: the robot frame is at height z
    edges = np.array([[[1.0, 2.0], [3.0, 4.0]]])
    assert np.allclose(edges_to_world(scene.robot, edges), [[[1, 2, 0.4], [3, 4, 0.4]]])
    default = load_scene("default")
    from oirrt3d.sampling import InformedSampler

    sampler = InformedSampler(default.space, default.start, default.goal)
    vertices, faces = ellipsoid_mesh(sampler, 1.2 * sampler.c_min)
    h = sampler.heuristic(vertices.astype(float))
    assert np.allclose(h, 1.2 * sampler.c_min, rtol=1e-4)
    assert ellipsoid_mesh(sampler, np.inf) is None
    assert ellipsoid_mesh(InformedSampler(scene.space, scene.start, scene.goal), 30.0) is None  # 2-D
    from oirrt3d.space import ConfigurationSpace, se2_space

    se2 = InformedSampler(se2_space([0.0, 0.0], [4.0, 4.0]), np.array([0.5, 0.5, 0.0]), np.array([3.0, 3.0, 1.0]))
    assert ellipsoid_mesh(se2, 2.0 * se2.c_min) is None  # SE(2): no ellipsoid, not a broken mesh
    joints = ConfigurationSpace([-3.0] * 3, [3.0] * 3)  # a 3-joint arm: R^3, but of joint angles
    arm = types.SimpleNamespace(translation=lambda qs: np.column_stack([np.cos(qs[:, 0]), np.sin(qs[:, 0]), qs[:, 1]]))
    sampler = InformedSampler(joints, np.zeros(3), np.ones(3))
    assert ellipsoid_mesh(sampler, 2.0 * sampler.c_min, arm) is None
    assert ellipsoid_mesh(sampler, 2.0 * sampler.c_min, default.robot) is not None  # a point robot in R^3


def test_planning_job_runs_off_thread_is_throttled_and_stops():
    scene = load_scene("maze")
    reports, done = [], threading.Event()
    job = PlanningJob(scene, "i-rrt-star", None, 3600.0, 0, reports.append, lambda r, e: done.set(), interval=0.1)
    job.start()
    assert job.running  # start() returned while the planner runs in its thread
    assert wait_for(lambda: len(reports) >= 4)
    job.stop()
    assert done.wait(60) and not job.running
    elapsed = [r.elapsed for r in reports]
    assert all(b - a >= 0.09 for a, b in zip(elapsed[:-2], elapsed[1:-1], strict=False))  # throttled
    assert job.result is not None and job.result.stats["time"] < 3600.0


class HeadlessTab:
    """A tab without a browser, for a :class:`Session`: the GUI and scene of a server of its own
    (the handles hold what a page would show), notifications and downloads kept."""

    def __init__(self, server) -> None:
        self.server, self.gui, self.scene = server, server.gui, server.scene
        self.camera = types.SimpleNamespace(position=None, look_at=None)
        self.client_id = -1
        self.notifications: list = []
        self.downloads: list = []

    def atomic(self):
        return self.server.atomic()

    def add_notification(self, title, body, **_):
        self.notifications.append((title, body))

    def send_file_download(self, name, data):
        self.downloads.append((name, data))


@pytest.fixture
def headless():
    """``open(scene)`` -> a Session on that scene, in a tab without a browser."""
    opened = []

    def open_session(scene: str):
        app = ViewerApp(scene, port=0)
        session = Session(app, HeadlessTab(app.server))
        opened.append((app, session))
        assert session.open_scene(app.catalogue()[app.initial]), session.controls.status.content
        return session

    yield open_session
    for app, session in opened:
        session.close()
        app.stop()


def ask(session, **values) -> None:
    """Type ``values`` into the session's widgets (``iterations="200"``, ``seed="1"``, ...)."""
    for name, value in values.items():
        getattr(session.controls, name).value = value


def finish(session):
    """Wait for the session's planning run to end; its result."""
    session.job.thread.join(600)
    assert not session.job.running
    return session.job.result


def drawn_poses(drawing) -> np.ndarray:
    """Where a RobotDrawing's nodes are, as poses ``(B, 4, 4)``."""
    out = []
    for handle in drawing.handles:
        T = np.eye(4)
        T[:3, :3] = viser.transforms.SO3(np.asarray(handle.wxyz)).as_matrix()
        T[:3, 3] = handle.position
        out.append(T)
    return np.array(out)


def test_a_run_in_the_viewer_is_the_run_the_cli_makes(headless):
    """Drawing the informed set (samples and ellipsoid) at every report must not touch the
    planner: with the same seed and iteration cap the run equals ``plan``'s, in SE(3) too."""
    from oirrt3d.planners import plan

    for scene_name in ("Easy", "default"):
        session = headless(scene_name)
        session.controls.show.samples.value = session.controls.show.ellipsoid.value = True
        session.progress_interval = 0.0  # draw at every report
        session.controls.planner_pick.value = "I-RRT*"
        ask(session, iterations="1500", seed="7", time_limit="3600")
        session.plan()
        shown = finish(session)
        assert shown.solved and "samples" in session.nodes  # the informed set was drawn
        cli = plan(load_scene(scene_name), "i-rrt-star", max_iterations=1500, seed=7)
        assert shown.cost == cli.cost and shown.stats["iterations"] == cli.stats["iterations"]
        assert np.array_equal(shown.path, cli.path)
        assert shown.stats["informed_acceptance"] == cli.stats["informed_acceptance"]


def test_the_world_changes_in_the_tab_and_the_next_run_plans_in_it(headless):
    """Edits of the open scene's world (the World folder's, or Python's through edit_world):
    obstacles appear, move and go in the tab, the ends are checked again, a run started before
    keeps its world, and the next run plans in the new one."""
    session = headless("default")
    session.controls.replan.value = False
    drawn = session.world_drawing
    names = session.current.world.names()
    assert len(drawn.handles) == len(session.current.obstacles) == len(names)
    first = session.current.world[names[0]][0]
    node = drawn.node(first)
    session.world_controls.pick.value = names[0]
    session.world_controls.move_mode.value = True
    assert session.world_controls.gizmo.visible
    np.testing.assert_allclose(session.world_controls.gizmo.position, session.current.world.pose(names[0])[:3, 3])
    session.edit_world(lambda world: world.remove(names[0]))
    assert node not in {h.name for _, h in drawn.handles.values()} and len(drawn.handles) == len(names) - 1
    assert session.world_controls.pick.value == names[1] and names[0] not in session.world_controls.pick.options
    start = session.start
    session.edit_world(
        lambda world: world.add("on the start", ("sphere", 0.3), session.current.kind.translation(start[None])[0])
    )
    assert session.ends.valid["start"] is False and "on the start: added" in session.controls.status.content
    ask(session, iterations="50", time_limit="3600")
    session.plan()
    assert "the start is **in collision" in session.controls.status.content and session.job is None
    session.edit_world(lambda world: world.move("on the start", [50.0, 50.0, 50.0]))
    assert session.ends.valid["start"] is True
    session.edit_world(lambda world: world.add("on the start", ("sphere", 0.3)))  # a taken name
    assert "cannot change the world: name: the world already has" in session.controls.status.content
    session.plan()
    result = finish(session)
    assert result.solved and len(drawn.handles) == len(names)
    assert session.current.problem.checker.is_valid(result.path[0])


def planning_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "oirrt3d-plan" and t.is_alive()]


def test_a_burst_of_plan_clicks_runs_one_planner_and_stop_and_close_end_it(headless):
    """20 Plan clicks at once (and the replan timer among them): never two planning threads,
    one run at the end, which Stop ends; an older run's callbacks touch nothing."""
    session = headless("maze")
    session.controls.time_limit.value = "3600"
    before = set(planning_threads())
    most, go, watching = [0], threading.Barrier(21), [True]

    def watch():
        while watching[0]:
            most[0] = max(most[0], len(set(planning_threads()) - before))

    watcher = threading.Thread(target=watch)
    watcher.start()
    clicks = [threading.Thread(target=lambda: (go.wait(), session.plan())) for _ in range(20)]
    for c in clicks:
        c.start()
    go.wait()
    session._replan_soon(0.0)
    for c in clicks:
        c.join(120)
    assert wait_for(lambda: session.job is not None and session.job.running)
    time.sleep(0.3)  # the timer's plan, if it came last, restarts the run: let it
    watching[0] = False
    watcher.join()
    assert most[0] == 1, f"{most[0]} planning threads at once"
    assert 1 <= session.jobs_started <= 3  # the burst coalesced: the first, the newest, the timer's
    assert len(set(planning_threads()) - before) == 1
    session.stop()
    assert not set(planning_threads()) - before and not session.job.running
    assert wait_for(lambda: not session.controls.plan_button.disabled)
    assert session.result is session.job.result  # the newest run's, not an older one's
    session.plan()
    assert session.job.running
    session.close()
    assert not set(planning_threads()) - before, "closing the tab left a planner running"


def test_stopping_the_app_ends_every_tabs_planner():
    app = ViewerApp("maze", port=0)
    before = set(planning_threads())
    sessions = [Session(app, HeadlessTab(app.server)) for _ in range(2)]
    app.sessions.update(enumerate(sessions))
    for session in sessions:
        assert session.open_scene(app.catalogue()[app.initial])
        session.controls.time_limit.value = "3600"
        session.plan()
    assert len(set(planning_threads()) - before) == 2
    app.stop()
    assert not set(planning_threads()) - before


def test_each_tab_keeps_its_own_list_of_opened_files(own_scenes):
    app = ViewerApp("forest", port=0, scene_root=own_scenes["root"])
    try:
        one, two = Session(app, HeadlessTab(app.server)), Session(app, HeadlessTab(app.server))
        one.controls.scene_file.value = "a/scene.toml"
        assert one.open_from_page(), one.controls.status.content
        assert "alpha (a/scene.toml)" in one.catalogue() and "alpha (a/scene.toml)" in one.controls.scene_pick.options
        assert "alpha (a/scene.toml)" not in two.catalogue() and "alpha (a/scene.toml)" not in app.catalogue()
        assert "alpha (a/scene.toml)" not in two.controls.scene_pick.options
        one.close()
        two.close()
    finally:
        app.stop()


def test_a_shipped_name_never_opens_a_file_of_that_name_elsewhere(own_scenes, tmp_path, monkeypatch):
    """With ``--scene-root DIR``, ``forest`` typed in the page is the shipped forest, not
    ``./forest`` in the directory the viewer started in (outside DIR)."""
    from oirrt3d.loader import shipped_scenes

    monkeypatch.chdir(tmp_path)
    (tmp_path / "forest").write_text((own_scenes["root"] / "b" / "scene.toml").read_text())
    app = ViewerApp("default", port=0, scene_root=own_scenes["root"] / "a")
    try:
        session = Session(app, HeadlessTab(app.server))
        session.controls.scene_file.value = "forest"
        assert session.open_from_page(), session.controls.status.content
        assert session.scene.name == "forest" and session.scene.path == shipped_scenes()["forest"].resolve()
        assert session.controls.scene_pick.value == "forest"
        session.close()
    finally:
        app.stop()


def ws_handshake(url: str, headers: dict) -> str:
    """Open a WebSocket as viser's client does; "open" and the first message's size, or why not."""
    from websockets.sync.client import connect

    try:
        with connect(
            url, subprotocols=[f"viser-v{viser.__version__}"], additional_headers=headers, open_timeout=30
        ) as c:
            return f"open {len(c.recv(timeout=30))}"
    except Exception as exc:  # the refusal's type and text are what the test reads
        return f"{type(exc).__name__}: {exc}"


def http_get(port: int, target: str, headers: dict) -> str:
    """A raw GET to this machine's ``port`` with exactly the ``headers`` given; the answer's head."""
    import socket

    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        lines = [f"GET {target} HTTP/1.1", *(f"{k}: {v}" for k, v in headers.items()), "Connection: close", "", ""]
        sock.sendall("\r\n".join(lines).encode())
        return sock.recv(4096).decode(errors="replace")


def test_a_foreign_origin_a_missing_token_or_a_rebound_host_is_refused():
    import urllib.error
    import urllib.request

    app = ViewerApp("default", port=0)
    try:
        here = f"127.0.0.1:{app.port}"
        ws, token = f"ws://{here}/", app.token
        assert app.url == f"http://{here}/?token={token}"
        same = {"Origin": f"http://{here}"}
        for url, headers in (
            (ws + f"?token={token}", {"Origin": "https://evil.example"}),
            (ws + f"?token={token}", {"Origin": "null"}),
            (ws + f"?token={token}", {"Origin": f"http://127.0.0.1:{app.port + 1}"}),
            (ws, same),
            (ws + "?token=guess", same),
            (ws, {"Cookie": f"{app.server_cookie}=guess"}),
            (ws + f"?token={token}", {"Origin": f"http://{here}", "Host": f"127.0.0.1:{app.port}"}),  # two Hosts
        ):
            assert "HTTP 403" in ws_handshake(url, headers), (url, headers)
        assert ws_handshake(ws + f"?token={token}", same).startswith("open")
        assert ws_handshake(ws, {"Authorization": f"token {token}"}).startswith("open")  # a script
        assert ws_handshake(ws, {**same, "Cookie": f"{app.server_cookie}={token}"}).startswith("open")
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"http://{here}/", timeout=30)
        assert refused.value.code == 403 and b"token" in refused.value.read()
        page = urllib.request.urlopen(app.url, timeout=30)
        assert page.status == 200 and b'<div id="root">' in page.read()
        cookie = page.headers["Set-Cookie"]
        assert (
            cookie.startswith(f"{app.server_cookie}={token};") and "HttpOnly" in cookie and "SameSite=Strict" in cookie
        )
        # a DNS-rebound name: the page of evil.example, which now points here, asks for itself
        rebound = http_get(app.port, f"/?token={token}", {"Host": f"evil.example:{app.port}"})
        assert rebound.startswith("HTTP/1.1 403") and "loopback" in rebound
        assert http_get(app.port, f"/?token={token}", {"Host": f"localhost:{app.port}"}).startswith("HTTP/1.1 200")
        assert not app.sessions  # nothing refused got a session
    finally:
        app.stop()


def test_a_server_on_every_interface_keeps_the_token():
    import socket
    import urllib.error
    import urllib.request

    app = ViewerApp("default", host="0.0.0.0", port=0)
    try:
        assert app.url == f"http://{socket.gethostname()}:{app.port}/?token={app.token}"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"http://127.0.0.1:{app.port}/", timeout=30)
        assert refused.value.code == 403
        assert urllib.request.urlopen(f"http://127.0.0.1:{app.port}/?token={app.token}", timeout=30).status == 200
        assert "HTTP 403" in ws_handshake(f"ws://127.0.0.1:{app.port}/", {})
    finally:
        app.stop()


def test_a_viser_without_the_hook_fails_closed(monkeypatch):
    from oirrt3d.viewer import access

    monkeypatch.setattr(access, "_serve", access._original_serve)  # as if viser no longer called serve
    with pytest.raises(RuntimeError, match="without oirrt3d's access check"):
        access.guarded_server("127.0.0.1", 0, access.AccessGuard("secret", loopback=True))


@pytest.mark.parametrize(
    ("field", "text", "says"),
    [
        ("time_limit", "ten", "time limit (s): expected a number"),
        ("time_limit", "", "time limit (s): expected a number"),
        ("time_limit", "0", "time limit (s)"),
        ("time_limit", "-2", "time limit (s)"),
        ("time_limit", "nan", "time limit (s)"),
        ("time_limit", "1e9", "time limit (s)"),
        ("seed", "1.5", "seed: expected a whole number"),
        ("seed", "x", "seed: expected a whole number"),
        ("iterations", "0", "iterations: expected a whole number"),
    ],
)
def test_a_field_without_a_valid_number_says_so_and_does_not_plan(headless, field, text, says):
    session = headless("default")
    getattr(session.controls, field).value = text
    session.plan()
    assert session.job is None
    assert says in session.controls.status.content and repr(text) in session.controls.status.content


def test_an_arm_is_drawn_link_by_link_and_moved_by_its_joint_sliders(headless):
    session = headless("panda_shelf")
    robot, scene = session.current.robot, session.current
    ends = session.ends
    for key in ("start", "goal"):
        drawing = ends.drawings[key]
        assert len(drawing.handles) == len(robot.parts) == len(robot.body_meshes())
        assert np.allclose(drawn_poses(drawing), robot.body_poses(getattr(scene, key)), atol=1e-9)
        assert [s.label for s in ends.sliders[key]] == list(robot.coordinate_names)
        assert [s.min for s in ends.sliders[key]] == pytest.approx(scene.lower)
        assert [s.max for s in ends.sliders[key]] == pytest.approx(scene.upper)
    # a joint slider moves the start, and the drawing with it (the tool frame too)
    session.controls.replan.value = False
    q = scene.start.copy()
    q[3] += 0.3
    ends.sliders["start"][3].value = float(q[3])
    assert np.allclose(session.start, q)
    assert np.allclose(drawn_poses(ends.drawings["start"]), robot.body_poses(q), atol=1e-9)
    tool = robot.link_pose_array(q)[robot.tool_link][:3, 3]
    assert np.allclose(ends.gizmos["start"].position, tool)
    assert ends.drawings["start"].colour == COLOURS["start"]
    # a state in collision is drawn red, named in the status, and not planned from
    rng = np.random.default_rng(3)
    bad = next(x for x in scene.space.sample_uniform(rng, 200) if "touches" in scene.why_invalid(x))
    for i, value in enumerate(bad):
        ends.sliders["start"][i].value = float(value)
    assert np.allclose(session.start, bad)
    reason = scene.why_invalid(bad)
    assert ends.drawings["start"].colour == COLOURS["invalid"]
    assert reason in session.controls.status.content and "touches" in session.controls.status.content
    session.plan()
    assert session.job is None and "not planning" in session.controls.status.content
    # back to a valid start: the sliders replan on their own once they rest
    session.controls.replan.value = True
    for i, value in enumerate(scene.start):
        ends.sliders["start"][i].value = float(value)
    assert ends.drawings["start"].colour == COLOURS["start"]
    assert wait_for(lambda: session.job is not None), "the sliders did not replan"
    session.stop()


@pytest.mark.parametrize(("scene_name", "rotations"), [("piano", "yaw"), ("Easy", "se3"), ("ground", None)])
def test_rigid_ends_have_rotation_handles_where_the_robot_turns(headless, scene_name, rotations):
    from viser.transforms import SO3

    session = headless(scene_name)
    scene, robot = session.current, session.current.robot
    gizmo = session.ends.gizmos["goal"]
    assert gizmo.disable_rotations == (rotations is None)
    session.controls.replan.value = False
    turn = SO3.from_rpy_radians(0.2, -0.3, 1.1)
    target = 0.5 * (scene.robot.translation(scene.lower[None])[0] + scene.robot.translation(scene.upper[None])[0])
    gizmo.position, gizmo.wxyz = tuple(target), tuple(turn.wxyz)
    session.ends.dragged("goal", "end")
    q = session.goal
    R, t = robot.pose(q)
    if robot.planar:
        assert np.allclose(t[:2], target[:2]) and t[2] == pytest.approx(robot.z)
    else:
        assert np.allclose(t, target)
    if rotations == "yaw":
        assert q[robot.rotation_dofs[0]] == pytest.approx(1.1)  # the turn's yaw, the rest dropped
    elif rotations == "se3":
        assert np.allclose(R, turn.as_matrix(), atol=1e-9)
    # the gizmo snaps to the state it stands for, and the robot is drawn there
    assert np.allclose(gizmo.position, t) and np.allclose(SO3(np.asarray(gizmo.wxyz)).as_matrix(), R, atol=1e-9)
    assert np.allclose(drawn_poses(session.ends.drawings["goal"])[:, :3, 3], robot.body_poses(q)[:, :3, 3])


def test_the_default_entry_runs_the_spaces_default_with_its_optimiser_options(headless):
    """On a rigid body the picker's Default runs the rigid-body default, whose wrapping prunes
    first; an optimiser option typed on the page takes precedence."""
    session = headless("piano")
    ask(session, iterations="200", seed="1", time_limit="3600")
    session.plan()
    assert session.job.planner.options.first.tree == "lazy-connect"
    assert session.job.planner.optimiser.options == {"prune_first": True}
    finish(session)
    session.controls.optimiser_options.value = "prune_first=False"
    session.plan()
    assert session.job.planner.optimiser.options == {"prune_first": False}
    finish(session)


@pytest.mark.parametrize(("scene_name", "iterations"), [("default", "400"), ("piano", "400"), ("ur5_cell", "30")])
def test_the_path_slider_and_play_move_the_robot_along_the_path(headless, scene_name, iterations):
    from oirrt3d.viewer.session import state_along

    session = headless(scene_name)
    player = session.player
    assert player.play_button.disabled and player.state(0.5) is None
    ask(session, iterations=iterations, seed="1", time_limit="3600")
    session.plan()
    result = finish(session)
    assert result.solved and np.array_equal(player.path, result.path)
    assert not player.play_button.disabled
    space, robot = session.current.space, session.current.robot
    player.slider.value = 0.4
    q = state_along(space, result.path, 0.4)
    assert np.allclose(drawn_poses(player.drawing)[:, :3, 3], player.drawing.poses(q)[:, :3, 3])
    # the state 40 % of the way is 40 % of the path's length from the start
    length = space.path_length(result.path)
    from_start = np.concatenate([[0.0], space.distances(result.path[:-1], result.path[1:]).cumsum()])
    up_to_q = np.vstack([result.path[from_start < 0.4 * length], q])
    assert space.path_length(up_to_q) == pytest.approx(0.4 * length, rel=1e-6)
    assert session.current.is_valid(q)
    player.play(seconds=0.5)
    assert wait_for(lambda: not player.playing) and player.slider.value == 1.0
    assert np.allclose(drawn_poses(player.drawing)[:, :3, 3], robot.body_poses(result.path[-1])[:, :3, 3], atol=1e-9)


def test_real_time_plays_the_timed_trajectory_and_plots_its_velocities(headless):
    session = headless("ur5_cell")
    player = session.player
    ask(session, iterations="30", seed="1", time_limit="3600")
    session.plan()
    result = finish(session)
    assert result.solved
    player.real_time.value = True
    player._real_time_changed()  # what the checkbox's callback does
    traj = player.trajectory()
    assert traj is not None and traj is player.trajectory()  # timed once per path
    assert "Trajectory: **" in player.timing.content and player.velocity_plot.visible
    times, *velocities = player.velocity_plot.data
    assert np.array_equal(times, traj.times) and len(velocities) == 6
    assert np.array_equal(velocities[0], traj.velocities[:, 0])
    player.slider.value = 0.5
    q = traj.at(0.5 * traj.duration)[0][0]
    assert np.allclose(drawn_poses(player.drawing)[:, :3, 3], player.drawing.poses(q)[:, :3, 3])
    player.speed.value = "4x"
    started = time.perf_counter()
    player.play()
    assert wait_for(lambda: not player.playing) and player.slider.value == 1.0
    assert time.perf_counter() - started >= traj.duration / 4  # real time over the speed, not the even 4 s
    player.set_path(None)
    assert player.trajectory() is None


def test_real_time_without_limits_says_what_is_missing(headless):
    session = headless("forest")
    player = session.player
    ask(session, iterations="400", seed="1", time_limit="3600")
    session.plan()
    assert finish(session).solved
    player.real_time.value = True
    player._real_time_changed()
    assert player.trajectory() is None and not player.velocity_plot.visible
    assert "Real time needs limits" in player.timing.content and "[limits]" in player.timing.content
    player.play(seconds=0.2)  # still plays along the path
    assert wait_for(lambda: not player.playing) and player.slider.value == 1.0


def _need_browser():
    if CHROMIUM is None:
        if os.environ.get("CI") == "true":
            pytest.fail("Chromium is missing in CI: .ci/run must install Debian's chromium package")
        pytest.skip("browser tests need Chromium (apt-get install chromium); skipped locally")
    return pytest.importorskip("playwright.sync_api")


ARGS = [
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


SCENE_CANVAS = 'canvas[data-engine^="three.js"]'
"""The 3-D view's canvas (the page has others: the convergence plot's, and viser's own)."""


class Browsers:
    """Opens pages, each in a headless Chromium of its own: two pages with software WebGL in one
    browser stall each other under load (the second may never render, and clicks on it time
    out). Everything opened is closed when the test ends, failed or not."""

    def __init__(self, api) -> None:
        self.api, self.opened = api, []

    def new_page(self):
        browser = self.api.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        self.opened.append(browser)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.set_default_timeout(120_000)
        return page

    def close(self) -> None:
        for browser in self.opened:
            browser.close()


@pytest.fixture(scope="module")
def playwright_api():
    api = _need_browser()
    with api.sync_playwright() as p:
        yield p


@pytest.fixture
def browser(playwright_api):
    browsers = Browsers(playwright_api)
    yield browsers
    browsers.close()


@pytest.fixture
def app():
    a = ViewerApp("default", port=0)
    yield a
    a.stop()


SCENE_ARRIVED = """() => {
    const m = window.__viserMutable;
    return m !== undefined && ["/start", "/goal"].every(n => n in m.nodeRefFromName);
}"""


def wait_until_shown(page) -> None:
    """The page shows the viewer: its GUI (the Plan button), its scene's start and goal, and the
    3-D view's canvas; notifications are hidden so that they cover no button."""
    page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")
    page.get_by_role("button", name="Plan", exact=True).wait_for(state="visible")
    page.wait_for_function(SCENE_ARRIVED, polling=200)
    page.locator(SCENE_CANVAS).wait_for(state="visible")


def open_page(browser, app):
    """A new page on ``app`` and its server-side session, once the session has opened its scene
    and the page shows it."""
    before = set(app.sessions)
    page = browser.new_page()
    page.goto(app.url)
    assert wait_for(lambda: set(app.sessions) - before), "the server registered no session for the page"
    session = app.sessions[(set(app.sessions) - before).pop()]
    assert session.ready.wait(120), "the session did not open its scene"
    wait_until_shown(page)
    return page, session


def nodes(page):
    return set(page.evaluate("() => Object.keys(window.__viserMutable.nodeRefFromName)"))


def tree_nodes(page):
    """The nodes in the page's scene tree now (a removed node leaves it; its ref entry stays)."""
    return set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))


def view_drawn(page, shot: Path) -> bool:
    """The 3-D view, screenshot to ``shot``, shows the scene (not a blank canvas)."""
    from PIL import Image

    page.screenshot(path=str(shot))
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)[:, :900]  # left of the GUI panel
    return bool(pixels.std() > 10 and (pixels < 200).mean() > 0.02)


@pytest.mark.browser
def test_plan_from_the_page_and_screenshot(browser, app):
    page, session = open_page(browser, app)
    assert {"/obstacles/0", "/start", "/goal", "/bounds"} <= nodes(page)
    session.controls.planner_pick.value = "I-RRT*"
    ask(session, iterations="3000", time_limit="3600")
    page.get_by_role("button", name="Plan", exact=True).click()
    assert wait_for(lambda: session.best_path is not None), "no path shown"
    assert wait_for(lambda: {"/tree/00000", "/path/best", "/path/raw"} <= nodes(page))
    ARTIFACTS.mkdir(exist_ok=True)
    assert wait_for(lambda: view_drawn(page, ARTIFACTS / "viewer-planning.png")), "the 3-D view stays blank"
    assert wait_for(lambda: not session.job.running)
    assert "done" in session.controls.status.content
    html = session.snapshot_html()
    assert "<html" in html.lower() and len(html) > 100000
    data = session.result_json()
    assert data["solved"] and data["planner"] == "I-RRT*" and len(data["path"]) >= 2
    page.close()


@pytest.mark.browser
def test_an_arm_plans_in_the_page_drawn_link_by_link(browser):
    arm = ViewerApp("panda_shelf", port=0)
    try:
        page, session = open_page(browser, arm)
        parts = len(session.current.robot.parts)
        shown = nodes(page)
        assert {f"/robots/{key}/{i}" for key in ("start", "goal") for i in range(parts)} <= shown
        assert not any(n.startswith("/bounds") for n in shown)  # a joint space has no box in the world
        assert page.get_by_text("Start state").is_visible() and page.get_by_text("Goal state").is_visible()
        ask(session, iterations="40", time_limit="3600")  # the cap ends it, not the clock
        page.get_by_role("button", name="Plan", exact=True).click()
        assert wait_for(lambda: session.job is not None and not session.job.running and session.result is not None, 600)
        assert session.result.solved, session.controls.status.content
        assert wait_for(lambda: {"/path/best", f"/robots/along/{parts - 1}"} <= nodes(page))
        page.get_by_role("button", name="Play", exact=True).click()
        assert wait_for(lambda: session.player.slider.value == 1.0), "play did not reach the goal"
        page.get_by_role("checkbox", name="Real time").check()
        assert wait_for(lambda: "Trajectory: " in session.player.timing.content), session.player.timing.content
        assert wait_for(lambda: page.get_by_text("Trajectory:").is_visible())
        session.player.slider.value = 0.0
        page.get_by_role("button", name="Play", exact=True).click()
        assert wait_for(lambda: session.player.slider.value == 1.0), "real-time play did not reach the goal"
        ARTIFACTS.mkdir(exist_ok=True)
        assert wait_for(lambda: view_drawn(page, ARTIFACTS / "viewer-arm.png")), "the 3-D view stays blank"
        page.close()
    finally:
        arm.stop()


@pytest.mark.browser
def test_an_arm_goal_as_a_pose_from_the_page(browser):
    """The page's "Goal as a pose" box: the session solves the goal tool link's pose into a goal
    set and shows the gizmo; Plan from the page ends the path in that set, at the pose."""
    arm = ViewerApp("panda_shelf", port=0)
    try:
        page, session = open_page(browser, arm)
        ends = session.ends
        session.controls.replan.value = False  # Plan starts the run, not the goal's change
        assert "/goal_pose" in nodes(page) and not ends.pose_gizmo.visible
        page.get_by_text("Goal state").click()  # the folder opens (it starts closed)
        page.get_by_role("checkbox", name="Goal as a pose").check()
        # the goal set is taken before the status says so: wait for both
        solved = "inverse kinematics solutions"
        assert wait_for(lambda: ends.goal_set is not None and solved in session.controls.status.content), (
            session.controls.status.content
        )
        assert ends.pose_gizmo.visible
        goal = ends.goal_pose()
        ask(session, iterations="200", seed="1", time_limit="3600")
        page.get_by_role("button", name="Plan", exact=True).click()
        assert wait_for(lambda: session.job is not None and not session.job.running and session.result is not None, 600)
        result = session.result
        assert result.solved and any(np.array_equal(result.path[-1], g) for g in ends.goal_set)
        position_error, angle_error = goal.errors(session.current.robot.link_pose_array(result.path[-1])[
            session.current.robot.tool_link])  # fmt: skip
        assert position_error <= goal.position_tolerance and angle_error <= goal.angle_tolerance
        page.close()
    finally:
        arm.stop()


@pytest.mark.browser
def test_an_obstacle_removed_and_added_from_the_page_goes_and_comes(browser, app):
    page, session = open_page(browser, app)
    session.controls.replan.value = False
    names = session.current.world.names()
    first = session.world_drawing.node(session.current.world[names[0]][0])
    assert wait_for(lambda: first in tree_nodes(page))  # the page has drawn it
    page.get_by_text("World", exact=True).click()  # the folder opens (it starts closed)
    page.get_by_role("button", name="Remove it", exact=True).click()
    assert wait_for(lambda: first not in tree_nodes(page)), session.controls.status.content
    assert session.current.world.names() == names[1:]
    page.get_by_role("button", name="Add a box", exact=True).click()
    assert wait_for(lambda: "box 1" in session.current.world), session.controls.status.content

    def added() -> str | None:  # the new box's node, once the session has drawn it
        return session.world_drawing.node(session.current.world["box 1"][0])

    assert wait_for(lambda: added() is not None)
    assert wait_for(lambda: added() in tree_nodes(page))
    assert wait_for(
        lambda: "box 1: added" in page.inner_text("body") or "added **box 1**" in session.controls.status.content
    )
    page.close()


@pytest.mark.browser
def test_two_pages_plan_independently_and_closing_one_stops_it(browser, app):
    a, sa = open_page(browser, app)
    b, sb = open_page(browser, app)
    assert sa is not sb
    sb.open_scene("forest")
    ask(sa, planner_pick="I-RRT*", time_limit="600")  # still running when closed
    ask(sb, planner_pick="RS OIB-RRT", iterations="3000", time_limit="3600")
    a.get_by_role("button", name="Plan", exact=True).click()
    b.get_by_role("button", name="Plan", exact=True).click()
    assert wait_for(lambda: sa.best_path is not None and sb.best_path is not None)
    assert sa.scene.name == "default" and sb.scene.name == "forest"
    assert not np.array_equal(sa.best_path[-1], sb.best_path[-1])
    job_a = sa.job
    assert job_a.running, (sa.controls.status.content, job_a.result, getattr(job_a, "error", None))
    a.close()  # mid-plan
    assert wait_for(lambda: not job_a.running), "closing the tab did not stop its planner"
    assert wait_for(lambda: sa.closed and sa.scene is None)
    assert wait_for(lambda: not sb.job.running)
    assert "done" in sb.controls.status.content and sb.best_path is not None
    b.close()


@pytest.mark.browser
def test_errors_invalid_placements_and_replay(browser, app, tmp_path):
    page, session = open_page(browser, app)
    session.controls.scene_file.value = str(tmp_path / "missing.toml")
    page.get_by_role("button", name="Open scene", exact=True).click()
    assert wait_for(lambda: "cannot open" in session.controls.status.content)
    assert wait_for(lambda: "cannot open" in page.inner_text("body"))
    assert session.scene.name == "default"  # the old scene stays
    # a start dragged into an obstacle is shown as such and not planned
    session.controls.replan.value = True
    session.ends.gizmos["start"].position = (5.0, 4.25, 2.0)  # inside the dividing wall
    session.ends.dragged("start", "end")
    assert "in collision" in session.controls.status.content and session.job is None
    # optimiser options from the page: a bad one is reported, a good one is used
    session.ends.gizmos["start"].position = (1.5, 8.0, 1.0)
    session.controls.replan.value = False
    session.ends.dragged("start", "end")
    ask(session, planner_pick="GB OIB-RRT", optimiser_options="bogus=1")
    session.plan()
    assert "cannot plan" in session.controls.status.content and "bogus" in session.controls.status.content
    ask(session, optimiser_options="alpha_init=0.1, constraints=equality", time_limit="1")
    session.plan()
    assert session.job.planner.optimiser.options == {"alpha_init": 0.1, "constraints": "equality"}
    assert wait_for(lambda: not session.job.running)
    # planner options likewise
    ask(session, planner_pick="WP OIB-RRT", optimiser_options="")
    session.controls.planner_options.value = "informed_cost=sometimes"
    session.plan()
    assert "cannot plan" in session.controls.status.content and "informed_cost" in session.controls.status.content
    session.controls.planner_options.value = "informed_cost=planner, first_tree=connect"
    session.plan()
    assert session.job.planner.informed_cost == "planner" and session.job.planner.options.first.tree == "connect"
    assert wait_for(lambda: not session.job.running)
    page.close()
    # replay of a stored run
    scene = load_scene("default")
    from oirrt3d.planners import plan

    result = plan(scene, "ib-rrt", max_iterations=500, seed=1)
    replay = Replay("default", "IB-RRT", result.path, list(result.trace), list(result.raw_trace))
    other = ViewerApp(port=0, replay=replay)
    try:
        page, session = open_page(browser, other)
        assert np.array_equal(session.best_path, result.path)
        assert wait_for(lambda: "/path/best" in nodes(page))
        assert "replay" in session.controls.status.content
        page.close()
    finally:
        other.stop()


def test_every_planner_name_is_offered_and_options_parse():
    from oirrt3d import load_scene
    from oirrt3d.planners import DEFAULT, ONE_WAY_DEFAULT, RIGID_BODY_DEFAULT
    from oirrt3d.planners.options import parse_option, parse_options
    from oirrt3d.viewer.app import DEFAULT_LABEL, NAMES, picked

    assert len(NAMES) == 16 and {p for p, _, _ in NAMES.values()} == set(PLANNERS) | {None}
    assert next(iter(NAMES)) == DEFAULT_LABEL
    # the default entry is the scene's robot kind's default, the others are what they say
    box, easy, car = load_scene("default"), load_scene("Easy"), load_scene("parking_forward")
    assert picked(DEFAULT_LABEL, box) == ("ib-rrt", "wrapping", DEFAULT.options, {})
    assert picked(DEFAULT_LABEL, easy) == ("ib-rrt", "wrapping", RIGID_BODY_DEFAULT.options, {"prune_first": True})
    assert picked(DEFAULT_LABEL, car) == ("ib-rrt", "shortcut", ONE_WAY_DEFAULT.options, {})
    assert picked("RS OI-RRT*", box) == ("i-rrt-star", "shortcut", {}, {})
    assert parse_options(" eps=1e-4, constraints = equality ") == {"eps": 1e-4, "constraints": "equality"}
    assert parse_options("") == {}
    # the page reads options as the command line does: dashes, bare words, commas inside values
    text = "first-tree=connect, weights=[1, 2.5], name='a,b'"
    assert parse_options(text) == {"first_tree": "connect", "weights": [1, 2.5], "name": "a,b"}
    assert parse_option("first-tree=connect") == ("first_tree", "connect")
    with pytest.raises(ValueError, match="planner options: expected KEY=VALUE"):
        parse_options("alpha", "planner options")


def test_view_command_serves_a_replay(tmp_path):
    import subprocess
    import sys
    import urllib.request

    from oirrt3d.benchmark.config import load_config
    from oirrt3d.benchmark.runner import run_benchmark

    config = tmp_path / "b.toml"
    config.write_text("time_limit = 0.3\nruns = 1\nscenes = ['default']\n[[planners]]\nplanner = 'ib-rrt'\n")
    db = tmp_path / "r.db"
    run_benchmark(load_config(config), str(db), workers=1, quiet=True)
    cmd = [sys.executable, "-m", "oirrt3d", "view", "--db", str(db), "--run", "1", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        url = None
        deadline = time.time() + 60
        while url is None and time.time() < deadline:  # viser prints its own banner first
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("oirrt3d viewer on "):
                url = line.split()[3]
        assert url is not None and url.startswith("http://127.0.0.1:"), "the viewer did not say where it listens"
        assert b'<div id="root">' in urllib.request.urlopen(url, timeout=30).read()
    finally:
        proc.terminate()
        proc.wait(10)
    bad = subprocess.run([sys.executable, "-m", "oirrt3d", "view", "--db", str(db)], capture_output=True, text=True)
    assert bad.returncode == 2 and "--db and --run go together" in bad.stderr


@pytest.mark.browser
def test_a_scene_file_from_the_command_line_plans_in_the_page(browser, own_scenes):
    """`oirrt3d view a/scene.toml`: the page builds its GUI with the file in the picker, and Plan
    plans on it."""
    import subprocess
    import sys

    root = own_scenes["root"]
    cmd = [sys.executable, "-m", "oirrt3d", "view", "a/scene.toml", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        deadline = time.time() + 60
        while url is None and time.time() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("oirrt3d viewer on "):
                url = line.split()[3]
        assert url is not None, proc.stderr.read() if proc.poll() is not None else "no banner"
        page = browser.new_page()
        page.goto(url)
        wait_until_shown(page)
        plan_button = page.get_by_role("button", name="Plan", exact=True)
        inputs = "() => [...document.querySelectorAll('input')].map(i => i.value)"
        assert wait_for(lambda: "alpha (a/scene.toml)" in page.evaluate(inputs)), page.evaluate(inputs)
        assert wait_for(lambda: {"/obstacles/2", "/start", "/goal"} <= nodes(page))
        plan_button.click()
        assert wait_for(lambda: "/path/best" in nodes(page)), page.inner_text("body")
        assert wait_for(lambda: "done" in page.inner_text("body"))
        page.close()
    finally:
        proc.terminate()
        try:
            _, err = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            err = ""
    assert "Traceback" not in err and "ValueError" not in err, err


@pytest.mark.browser
def test_the_file_box_opens_files_under_the_scene_root_only(browser, own_scenes):
    root = own_scenes["root"]
    app = ViewerApp("forest", port=0, scene_root=root / "a")
    try:
        page, session = open_page(browser, app)
        assert session.scene.name == "forest"
        session.controls.scene_file.value = "scene.toml"  # relative to the root
        page.get_by_role("button", name="Open scene", exact=True).click()
        # the click's thread sets the picker after the scene: wait for both
        opened = "alpha (scene.toml)"
        assert wait_for(lambda: session.scene.name == "alpha" and session.controls.scene_pick.value == opened)
        assert opened in session.controls.scene_pick.options
        for text in ("../b/scene.toml", str(root / "b" / "scene.toml"), "/etc/hostname"):
            session.controls.scene_file.value = text
            page.get_by_role("button", name="Open scene", exact=True).click()
            assert wait_for(lambda: "outside the scene root" in session.controls.status.content), (
                session.controls.status.content
            )
            assert session.scene.name == "alpha"  # the old scene stays
        assert wait_for(lambda: "outside the scene root" in page.inner_text("body"))
        session.controls.scene_file.value = ""
        session.controls.scene_pick.value = "forest"
        page.get_by_role("button", name="Open scene", exact=True).click()
        assert wait_for(lambda: session.scene.name == "forest")
        page.close()
    finally:
        app.stop()


@pytest.mark.browser
def test_a_replay_of_an_own_scene_shows_and_plans(browser, own_scenes):
    """``oirrt3d view --db --run`` of a run on a scene file outside scenes/: the page shows the
    stored path, the scene joins the picker, and Plan plans on it like on a shipped scene."""
    from oirrt3d.benchmark.config import load_config
    from oirrt3d.benchmark.database import load_run, open_database
    from oirrt3d.benchmark.runner import run_benchmark

    root = own_scenes["root"]
    config = root / "own.toml"
    config.write_text("time_limit = 0.3\nruns = 1\nscenes = ['b/scene.toml']\n[[planners]]\nplanner = 'ib-rrt'\n")
    run_benchmark(load_config(config), str(root / "r.db"), workers=1, quiet=True)
    run = load_run(open_database(root / "r.db"), 1)
    replay = Replay(run["scene"], run["planner"], np.array(run["path"]), run["trace"], run["raw_trace"])
    app = ViewerApp(port=0, replay=replay, scene_root=root)
    try:
        page, session = open_page(browser, app)
        assert wait_for(lambda: session.scene is not None and session.scene.name == "beta")
        assert session.controls.scene_pick.value == "beta (b/scene.toml)" and np.array_equal(
            session.best_path, replay.path
        )
        assert wait_for(lambda: "/path/best" in nodes(page))
        ask(session, iterations="2000", time_limit="3600")  # the cap ends it, not the clock
        page.get_by_role("button", name="Plan", exact=True).click()
        assert wait_for(lambda: session.job is not None and not session.job.running and session.result is not None)
        assert session.result.solved and "done" in session.controls.status.content
        page.close()
    finally:
        app.stop()


def test_a_car_plans_in_the_viewer_and_its_path_is_drawn_along_its_curves(headless):
    session = headless("parking_forward")
    gizmo = session.ends.gizmos["goal"]
    assert not gizmo.disable_rotations and tuple(gizmo.active_axes) == (True, True, False)  # on the plane
    ask(session, iterations="600", seed="4", time_limit="3600")
    session.plan()
    shown = finish(session)
    assert shown.solved and shown.planner.startswith("RS OIB-RRT")  # the one-way car's default
    segments = session.nodes["best"].points
    # pieces along the curves (at least one per segment), ending where the path does, as long as it
    assert len(segments) >= len(shown.path) - 1
    scene = session.current
    assert np.allclose(segments[0, 0], scene.robot.translation(shown.path[:1])[0], atol=1e-5)
    assert np.allclose(segments[-1, 1], scene.robot.translation(shown.path[-1:])[0], atol=1e-5)
    length = np.linalg.norm(segments[:, 1, :2] - segments[:, 0, :2], axis=1).sum()
    assert length == pytest.approx(shown.cost, rel=1e-3)


def test_an_arm_goal_as_a_pose_solves_its_goal_set_and_plans_to_it(headless):
    from viser.transforms import SO3

    session = headless("panda_shelf")
    scene, ends = session.current, session.ends
    session.controls.replan.value = False
    assert ends.pose_gizmo is not None and not ends.pose_gizmo.visible
    ends.pose_mode.value = True  # the gizmo appears at the goal's tool link, and its set is solved
    tool = scene.robot.link_pose_array(scene.goal)[scene.robot.tool_link]
    assert ends.pose_gizmo.visible and np.allclose(ends.pose_gizmo.position, tool[:3, 3])
    assert ends.goal_set is not None and len(ends.goal_set) >= 2
    assert "inverse kinematics solutions" in session.controls.status.content
    # dragged: the goal arm follows the hand; let go: the pose's goal set, nearest the start first
    target = tool.copy()
    target[:3, 3] += [0.0, 0.05, 0.03]
    ends.pose_gizmo.position = tuple(target[:3, 3])
    ends.pose_dragged("drag")
    follow = scene.robot.link_pose_array(session.goal)[scene.robot.tool_link]
    assert np.linalg.norm(follow[:3, 3] - target[:3, 3]) < 1e-3
    ends.pose_dragged("end")
    posed = scene.with_pose_goal(ends.goal_pose(), seed=0)
    assert np.array_equal(ends.goal_set, posed.goals) and np.array_equal(session.goal, posed.goals[0])
    assert [s.value for s in ends.sliders["goal"]] == pytest.approx(posed.goals[0])
    assert ends.drawings["goal"].colour == COLOURS["goal"]
    problem = session.problem()
    assert np.array_equal(problem.goals, posed.goals)
    ask(session, iterations="200", seed="1")
    session.plan()
    result = finish(session)
    assert result.solved and any(np.array_equal(result.path[-1], g) for g in posed.goals)
    # a pose out of reach: red, the status says so, and no run starts
    ends.pose_gizmo.position = (3.0, 0.0, 0.5)
    ends.pose_gizmo.wxyz = tuple(SO3.identity().wxyz)
    ends.pose_dragged("end")
    assert ends.goal_set is None and ends.drawings["goal"].colour == COLOURS["invalid"]
    assert "no attempt" in session.controls.status.content
    session.plan()
    assert session.job is None or session.job.result is result
    assert "no collision-free solution" in session.controls.status.content
    # a goal slider moved by hand: the goal is a state again
    ends.sliders["goal"][0].value = float(scene.goal[0])
    assert not ends.pose_mode.value and not ends.pose_gizmo.visible and ends.goal_set is None
