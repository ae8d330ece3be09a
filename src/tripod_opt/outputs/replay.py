"""A 3-D replay of one gait cycle in the browser: `replay_<gait>.html`, one self-contained file.

The robot is drawn from the URDF's visual geometry by Pinocchio's own MeshCat viewer
(`pinocchio.visualize.MeshcatVisualizer`): its `display(q)` places every link, and here it does so into
the frames of a MeshCat animation instead of a live scene. Beside the robot the scene has the wall, the
foot pins (the URDF's `foot_<i>_pin` joints, a length h from the shank tip to the wall), every foothold of
the cycle, the stance feet (green discs, shown while the foot is on the wall), the support line of each
swing phase with the ZMP on it (green inside the segment, red outside) and each swing foot's path.

Why MeshCat, and no server. MeshCat is the viewer Pinocchio's visualisation module supports best (it needs
no ROS, no GUI toolkit and no display), and its viewer is one JavaScript bundle (three.js with its own
decoder) that ships inside the `meshcat` package. A MeshCat scene is a list of msgpack commands
(`set_object`, `set_transform`, `set_property`, `set_animation`); MeshCat's own Python client sends them
to a ZeroMQ server, which keeps them for a browser. Here the client's window is a recorder that keeps the
commands itself, and the page decodes them into the viewer synchronously: no server subprocess, no port,
no network, and the page opens from the file system with every asset inside it (the bundle's only URL is
the XHTML namespace name, never fetched).

The scene lives in the wall frame (docs/model.md "Frames and coordinates": x right, y up, z out of the
wall) under one node turned by +90° about x, so that MeshCat's vertical axis is the wall's y. The page
calls `tripodReplay.show(t)` to stop the animation at a time of the cycle (the browser test uses it) and
shows the time, the phase and the ZMP margin in a corner.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait

FRAME_STEP_S = 0.04  # the animation's keyframes: 25 per second of motion (three.js interpolates between them)
ROOT = "tripod"  # every node of the scene is under /meshcat/tripod, turned so that the wall's y is up
LEG_HEX = (0x1F77B4, 0xFF7F0E, 0x2CA02C)  # matplotlib's tab:blue, tab:orange, tab:green (drawing.LEG_COLOURS)
STANCE_HEX, ZMP_INSIDE_HEX, ZMP_OUTSIDE_HEX = 0x2CA02C, 0x2CA02C, 0xD62728
WALL_RGBA = (0.93, 0.93, 0.90, 1.0)
TRUNK_RGBA, PIN_RGBA = (0.70, 0.70, 0.74, 0.35), (0.25, 0.25, 0.25, 1.0)  # the trunk see-through: the ZMP is behind it
REPEAT = 1_000_000  # animation loops (three.js LoopRepeat count): for as long as the page is open
PIN_RADIUS_M, MARKER_RADIUS_M, LINE_RADIUS_M = 0.0015, 0.005, 0.0008
ABOVE_WALL_M = 0.0005  # markers drawn this far in front of the wall, so that the wall does not hide them


class _Recorder:
    """A MeshCat window that keeps the msgpack commands instead of sending them to a server."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import msgpack  # the C encoder (a dependency of Dask's distributed); MeshCat's own is pure Python
        import umsgpack

        def ext(obj):  # MeshCat lowers typed arrays to its encoder's extension type
            if isinstance(obj, umsgpack.Ext):
                return msgpack.ExtType(obj.type, obj.data)
            raise TypeError(f"replay: cannot encode {type(obj).__name__}")

        self.commands.append(msgpack.packb(command.lower(), default=ext))


class _Clips:
    """Keyframe tracks per scene node in MeshCat's animation layout, times in seconds (a clip's fps of 1).

    `at(t)` is a stand-in for a MeshCat visualizer: Pinocchio's `MeshcatVisualizer.display` places the links
    through it (`viewer[name].set_transform(T)`), as it would in a live scene."""

    def __init__(self) -> None:
        self.tracks: dict[str, dict[str, tuple[str, list, list]]] = {}

    def add(self, path: str, prop: str, jstype: str, t: float, value) -> None:
        _, times, values = self.tracks.setdefault(path, {}).setdefault(prop, (jstype, [], []))
        times.append(t)
        values.append(value)

    def transform(self, path: str, t: float, matrix: np.ndarray) -> None:
        import pinocchio as pin

        self.add(path, "position", "vector3", t, [float(x) for x in matrix[:3, 3]])
        self.add(path, "quaternion", "quaternion", t, [float(x) for x in pin.Quaternion(matrix[:3, :3]).coeffs()])

    def at(self, t: float) -> _Frame:
        return _Frame(self, ("meshcat",), t)

    def lower(self) -> list[dict]:
        """What `meshcat.animation.Animation.lower` gives (x, y, z, w quaternions, as three.js reads them)."""
        return [{"path": path, "clip": {"fps": 1, "name": "default", "tracks": [
            {"name": f".{prop}", "type": jstype, "keys": [{"time": t, "value": v} for t, v in zip(times, values)]}
            for prop, (jstype, times, values) in props.items()]}} for path, props in self.tracks.items()]


class _Frame:
    """One keyframe time of `_Clips` at one node path (MeshCat's `Visualizer[...]` interface)."""

    def __init__(self, clips: _Clips, path: tuple[str, ...], t: float) -> None:
        self.clips, self.path, self.t = clips, path, t

    def __getitem__(self, name: str) -> _Frame:
        return _Frame(self.clips, self.path + tuple(p for p in name.split("/") if p), self.t)

    def set_transform(self, matrix: np.ndarray) -> None:
        self.clips.transform("/" + "/".join(self.path), self.t, np.asarray(matrix))

    def set_property(self, prop: str, jstype: str, value) -> None:
        self.clips.add("/" + "/".join(self.path), prop, jstype, self.t, value)


def _placement(position, axis=None) -> np.ndarray:
    """4×4 transform at `position` (wall frame) whose local y axis (a three.js cylinder's axis) is `axis`."""
    transform = np.eye(4)
    transform[:3, 3] = position
    if axis is not None:
        y = np.asarray(axis, float) / np.linalg.norm(axis)
        z = np.array([0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x = np.cross(y, z)
        x /= np.linalg.norm(x)
        transform[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    return transform


def _visual_model(robot: Robot):
    """The URDF's visual geometry on the loaded model, plus the foot pins (the URDF's fixed joints
    `foot_<i>_pin` carry no geometry): a cylinder from each shank tip to the wall."""
    import coal
    import pinocchio as pin

    visual = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.GeometryType.VISUAL)
    for obj in visual.geometryObjects:
        obj.meshColor = np.array(TRUNK_RGBA if obj.parentJoint == 1 else (*_rgb(LEG_HEX[_leg_of(robot, obj)]), 1.0))
    h = robot.body_height_m
    for i, frame_id in enumerate(robot.foot_frame_ids):
        frame = robot.model.frames[frame_id]
        mid = frame.placement.copy()
        mid.translation = frame.placement.translation + np.array([0.0, 0.0, h / 2])
        pin_obj = pin.GeometryObject(f"pin_{i + 1}", frame.parentJoint, frame_id, mid, coal.Cylinder(PIN_RADIUS_M, h))
        pin_obj.meshColor = np.array(PIN_RGBA)
        visual.addGeometryObject(pin_obj)
    return visual


def _leg_of(robot: Robot, obj) -> int:
    """0-based leg of a geometry object attached to a leg joint."""
    name = robot.model.names[obj.parentJoint]
    return int(name.rsplit("_", 1)[1]) - 1


def _rgb(hex_colour: int) -> tuple[float, float, float]:
    return ((hex_colour >> 16) / 255.0, ((hex_colour >> 8) & 0xFF) / 255.0, (hex_colour & 0xFF) / 255.0)


def _material(hex_colour: int, opacity: float = 1.0):
    import meshcat.geometry as mg

    material = mg.MeshPhongMaterial(color=hex_colour)  # the material Pinocchio gives the links: one shader
    if opacity < 1.0:
        material.transparent, material.opacity = True, opacity
    return material


def _frame_indices(t: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Keyframe samples: every FRAME_STEP_S of motion, the last sample, and each phase's first, so that what a
    phase shows (the stance discs, its support line) switches on time (three.js holds a boolean key)."""
    step = max(1, int(round(FRAME_STEP_S / max(float(np.median(np.diff(t))), 1e-9))))
    starts = np.flatnonzero(np.diff(phase) != 0) + 1
    return np.unique(np.concatenate([np.arange(0, t.size, step), [t.size - 1], starts]))


def _scene(vis, gait: Gait, analysis: GaitAnalysis) -> None:
    """The static objects (wall, footholds, swing paths, support lines) and the animated markers' shapes."""
    import meshcat.geometry as mg

    traj, feet = analysis.traj, analysis.torques.foot_positions_m
    spots = np.array([gait.phases[0].footholds_start_m] + [p.footholds_end_m for p in gait.phases]).reshape(-1, 2)
    points = np.concatenate([spots, traj.q[:, :2]])
    lo, hi = points.min(axis=0) - 0.06, points.max(axis=0) + 0.06
    size = np.append(hi - lo, 0.002)
    vis[f"{ROOT}/wall"].set_object(mg.Box(size.tolist()), _material(0xEDEDE6))
    vis[f"{ROOT}/wall"].set_transform(_placement([*(lo + hi) / 2, -0.001]))
    for k, spot in enumerate(np.unique(np.round(spots, 9), axis=0)):
        node = vis[f"{ROOT}/footholds/{k}"]
        node.set_object(mg.Cylinder(0.0005, 0.004), _material(0x9A9A9A))
        node.set_transform(_placement([*spot, ABOVE_WALL_M], axis=[0.0, 0.0, 1.0]))
    for phase in gait.swing_phases:
        rows = np.flatnonzero(traj.phase == phase.index)
        leg = phase.swing_leg - 1
        path = np.column_stack([feet[rows, leg], np.full(rows.size, ABOVE_WALL_M)]).T.astype(np.float32)
        line = mg.Line(mg.PointsGeometry(path), mg.LineBasicMaterial(color=LEG_HEX[leg], linewidth=2))
        vis[f"{ROOT}/swing_paths/phase_{phase.index}"].set_object(line)
        a, b = (phase.footholds_start_m[i - 1] for i in phase.stance_legs)
        support = vis[f"{ROOT}/support_lines/phase_{phase.index}"]
        support.set_object(mg.Cylinder(float(np.linalg.norm(b - a)), LINE_RADIUS_M), _material(0x555555))
        support.set_transform(_placement([*(a + b) / 2, ABOVE_WALL_M], axis=[*(b - a), 0.0]))
    for leg in range(3):  # discs flat on the wall: the cylinder's axis along the wall's normal
        node = vis[f"{ROOT}/stance/foot_{leg + 1}"]
        node.set_object(mg.Cylinder(0.001, MARKER_RADIUS_M), _material(STANCE_HEX, 0.8))
        node.set_transform(_placement([*feet[0, leg], ABOVE_WALL_M], axis=[0.0, 0.0, 1.0]))
    for colour, name in ((ZMP_INSIDE_HEX, "inside"), (ZMP_OUTSIDE_HEX, "outside")):
        vis[f"{ROOT}/zmp/{name}"].set_object(mg.Sphere(MARKER_RADIUS_M), _material(colour))


def _animate(viz, gait: Gait, analysis: GaitAnalysis) -> _Clips:
    """Keyframes of the robot (through Pinocchio's `display`), the stance discs, the ZMP and the support
    lines; the discs and the ZMP only move, so their orientation is set once, in `_scene`."""
    traj, zmp = analysis.traj, analysis.zmp
    clips, live = _Clips(), viz.viewer
    for k in _frame_indices(traj.t, traj.phase):
        t = float(traj.t[k])
        frame = viz.viewer = clips.at(t)
        viz.display(traj.q[k])
        phase = gait.phases[int(traj.phase[k])]
        for leg in range(3):
            node = frame[f"{ROOT}/stance/foot_{leg + 1}"]
            node.set_property("visible", "boolean", bool(traj.stance[k, leg]))
            clips.add(_path(node), "position", "vector3", t, [*map(float, traj.footholds[k, leg]), ABOVE_WALL_M])
        for swing in gait.swing_phases:
            frame[f"{ROOT}/support_lines/phase_{swing.index}"].set_property("visible", "boolean",
                                                                              swing.index == phase.index)
        defined = bool(np.isfinite(zmp.s[k]))
        inside = defined and bool(0.0 <= zmp.s[k] <= 1.0)
        point = [*map(float, zmp.point_m[k] if defined else traj.q[k, :2]), 2 * ABOVE_WALL_M]
        for name, shown in (("inside", defined and inside), ("outside", defined and not inside)):
            node = frame[f"{ROOT}/zmp/{name}"]
            node.set_property("visible", "boolean", shown)
            clips.add(_path(node), "position", "vector3", t, point)
    viz.viewer = live
    return clips


def _path(node: _Frame) -> str:
    return "/" + "/".join(node.path)


def _camera(vis, centre: np.ndarray) -> None:
    """Look at the wall from in front of it, a little from the right and from above (MeshCat's camera is
    a child of /Cameras/default: its origin is the orbit's centre, the position is in three.js's y-up axes)."""
    vis["/Cameras/default"].set_transform(_placement([centre[0] - 0.04, 0.0, centre[1]]))  # MeshCat's axes: y up is z
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.07, 0.06, 0.27])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)


def _meshcat_visualizer() -> type:
    """Pinocchio's `MeshcatVisualizer`. Importing `pinocchio.visualize` imports its Viser viewer too, which
    imports trimesh (0.8 s here, where yourdfpy has brought it) before it finds Viser missing and gives up.
    Without Viser that import is skipped: trimesh is marked absent while Pinocchio's module loads (the same
    outcome for Pinocchio, which then leaves its Viser viewer out as it would anyway)."""
    import importlib.util
    import sys

    skip = "trimesh" not in sys.modules and importlib.util.find_spec("viser") is None
    if skip:
        sys.modules["trimesh"] = None  # an import of it raises ImportError, which Pinocchio's module catches
    try:
        from pinocchio.visualize import MeshcatVisualizer
    finally:
        if skip:
            del sys.modules["trimesh"]
    return MeshcatVisualizer


def replay_html(robot: Robot, gait: Gait, analysis: GaitAnalysis, title: str) -> str:
    """The page: MeshCat's viewer bundle, the recorded commands, the legend and the time display."""
    import warnings

    with warnings.catch_warnings():  # meshcat imports its server module, which uses pyzmq's deprecated ioloop
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat

    MeshcatVisualizer = _meshcat_visualizer()  # noqa: N806 - a class

    recorder = _Recorder()
    vis = meshcat.Visualizer(window=recorder)
    turned = np.eye(4)
    turned[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]  # +90° about x: the wall's y is MeshCat's vertical z
    vis[ROOT].set_transform(turned)
    visual = _visual_model(robot)
    viz = MeshcatVisualizer(robot.model, None, visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=f"{ROOT}/robot")
    viz.display(analysis.traj.q[0])
    _scene(vis, gait, analysis)
    vis.set_animation(_animate(viz, gait, analysis), play=True, repetitions=REPEAT)
    _camera(vis, analysis.traj.q[:, :2].mean(axis=0))
    bundle = (Path(meshcat.viewer_assets_path()) / "dist" / "main.min.js").read_text()
    commands = [base64.b64encode(c).decode("ascii") for c in recorder.commands]
    return _page(title, bundle, commands, _timeline(gait, analysis))


def _timeline(gait: Gait, analysis: GaitAnalysis) -> dict:
    """What the page's corner shows at a time: the phases, and the ZMP margin at each output sample."""
    margin = analysis.zmp.margin_m
    return {
        "duration_s": float(gait.cycle_s),
        "phases": [{"start_s": p.start_s, "end_s": p.end_s, "swing_leg": p.swing_leg} for p in gait.phases],
        "t_s": np.round(analysis.traj.t, 6).tolist(),
        "zmp_margin_mm": [round(float(m) * 1e3, 3) if np.isfinite(m) else None for m in margin],
    }


def _page(title: str, bundle: str, commands: list[str], timeline: dict) -> str:
    legend = "".join(f'<li><span style="background:#{c:06x}"></span>{text}</li>' for c, text in (
        (STANCE_HEX, "stance foot on the wall"), (ZMP_INSIDE_HEX, "ZMP inside the support line"),
        (ZMP_OUTSIDE_HEX, "ZMP outside it"), (0x555555, "support line (swing phases)"),
        (LEG_HEX[0], "leg 1 and its swing path"), (LEG_HEX[1], "leg 2"), (LEG_HEX[2], "leg 3"),
        (0x9A9A9A, "footholds of the cycle")))
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; font: 13px sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#tripod-panel {{ position: absolute; left: 8px; top: 8px; font-size: 12px; max-width: 380px;
  background: rgba(255,255,255,0.85); padding: 6px 10px; border-radius: 4px; pointer-events: none; }}
#tripod-panel ul {{ list-style: none; margin: 4px 0 0; padding: 0; columns: 2; }}
#tripod-panel li span {{ display: inline-block; width: 10px; height: 10px; margin-right: 6px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="tripod-panel"><b>{title}</b><div id="tripod-time"></div><ul>{legend}</ul></div>
<script>
{bundle}
</script>
<script>
(function () {{
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  const commands = {json.dumps(commands)};
  for (const text of commands) {{
    const raw = atob(text);
    const bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
  const timeline = {json.dumps(timeline)};
  const label = document.getElementById("tripod-time");
  function describe(t) {{
    const phases = timeline.phases;
    let k = phases.length - 1;
    while (k > 0 && t < phases[k].start_s) k--;
    const leg = phases[k].swing_leg;
    let i = 0;
    while (i + 1 < timeline.t_s.length && timeline.t_s[i + 1] <= t) i++;
    const margin = timeline.zmp_margin_mm[i];
    return "t = " + t.toFixed(2) + " s of " + timeline.duration_s.toFixed(2) + " s, phase " + k +
      (leg ? " (swing leg " + leg + ")" : " (transfer)") +
      (leg && margin !== null ? ", ZMP margin " + margin.toFixed(2) + " mm" : "");
  }}
  function tick() {{
    label.textContent = describe(viewer.animator.time || 0);
    requestAnimationFrame(tick);
  }}
  tick();
  window.tripodReplay = {{
    loaded_ms: performance.now(),
    viewer: viewer,
    duration_s: timeline.duration_s,
    show: function (t) {{
      viewer.animator.pause();
      viewer.animator.seek(t);
      viewer.animator.display_progress(t);
      viewer.render();
    }},
    ready: true,
  }};
  const start = /[#&]t=([0-9.]+)/.exec(location.hash);  // replay_<gait>.html#t=2.5 opens paused at 2.5 s
  if (start) window.tripodReplay.show(parseFloat(start[1]));
}})();
</script>
</body>
</html>
"""


def write_replay(path: Path, robot: Robot, gait: Gait, analysis: GaitAnalysis) -> Path:
    """`replay_<gait>.html` of one gait (into the run's staging folder, which appears whole)."""
    path.write_text(replay_html(robot, gait, analysis, f"tripod_opt: {analysis.name} gait, one cycle"))
    return path


def write_replays(out: Path, robot: Robot, runs: dict[str, tuple[Gait, GaitAnalysis]]) -> list[Path]:
    """One replay per gait of the run, in `out`."""
    return [write_replay(out / f"replay_{name}.html", robot, gait, analysis) for name, (gait, analysis) in runs.items()]
