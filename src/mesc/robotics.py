"""A recorded game in the robotics tools' own format: MCAP with ROS 2 messages.

:func:`write_mcap` writes a ``mesc run`` folder's ``trajectory.nc`` as an MCAP file
(``mcap`` library, profile ``ros2``, CDR message encoding, ``ros2msg`` schemas of ROS 2
Humble) that Foxglove, PlotJuggler and ``ros2 bag play`` open without conversion and
without a ROS installation.  Topics (``R`` a robot's frame, ``pursuer_0`` ... ``evader_0``;
every time is seconds from the start of the game, as in ``trajectory.nc``):

| topic | message | what |
|---|---|---|
| ``/R/pose`` | ``geometry_msgs/msg/PoseStamped`` | in ``map``: the reference point (m), the heading as a yaw quaternion |
| ``/R/twist`` | ``geometry_msgs/msg/TwistStamped`` | in ``R``: the forward speed ``v`` (m/s), the turn rate ``omega`` (rad/s) |
| ``/R/cmd_vel`` | ``geometry_msgs/msg/Twist`` | the velocity the controller (or the evader's motion) commands, in the robot's frame (``linear.y``: the sideways part a differential drive cannot follow, which the autopilot steers away) |
| ``/R/wheel_torque`` | ``sensor_msgs/msg/JointState`` | the efforts of ``wheel_right``, ``wheel_left`` (N m) |
| ``/tf`` | ``tf2_msgs/msg/TFMessage`` | ``map`` -> each ``R`` |
| ``/obstacles`` | ``visualization_msgs/msg/MarkerArray`` | a cylinder per obstacle (its radius), once a second, or at every sample where they move |
| ``/sensing_ranges`` | ``visualization_msgs/msg/MarkerArray`` | discs of radius ``d_range`` and ``r_obs`` around each pursuer (in its frame), once a second |
| ``/metrics/P/distance_to_target_m`` | ``std_msgs/msg/Float64`` | pursuer ``P``'s distance to the evader it chases (m) |
| ``/metrics/min_pursuer_pursuer_m`` | ``std_msgs/msg/Float64`` | the closest pair of pursuers (centres, m) |
| ``/metrics/min_obstacle_clearance_m`` | ``std_msgs/msg/Float64`` | the smallest distance of a pursuer's centre to an obstacle's surface (m) |

Messages are encoded a block of samples at a time, with numpy, from one layout per message
type (:class:`Layout`: CDR's alignment rules applied once; every message of a topic has the
same layout), and written in time order; ``mcap_ros2`` decodes them (the tests read the
file back with it).  A game that failed is written up to its last finite sample.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .errors import OutputError

_SEP = "=" * 80 + "\n"
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_VEC3 = "float64 x\nfloat64 y\nfloat64 z\n"
_QUAT = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_POSE = "Point position\nQuaternion orientation\n"


def _deps(*pairs: tuple[str, str]) -> str:
    return "".join(f"{_SEP}MSG: {name}\n{text}" for name, text in pairs)


_STD = (("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME))

#: The ROS 2 (Humble) message definitions written as the schemas, with their dependencies.
SCHEMAS = {
    "geometry_msgs/msg/PoseStamped": "std_msgs/Header header\nPose pose\n"
    + _deps(
        *_STD,
        ("geometry_msgs/Pose", _POSE),
        ("geometry_msgs/Point", _VEC3),
        ("geometry_msgs/Quaternion", _QUAT),
    ),  # fmt: skip
    "geometry_msgs/msg/TwistStamped": "std_msgs/Header header\nTwist twist\n"
    + _deps(
        *_STD,
        ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"),
        ("geometry_msgs/Vector3", _VEC3),
    ),  # fmt: skip
    "geometry_msgs/msg/Twist": "Vector3 linear\nVector3 angular\n"
    + _deps(("geometry_msgs/Vector3", _VEC3)),
    "sensor_msgs/msg/JointState": "std_msgs/Header header\nstring[] name\nfloat64[] position\n"
    "float64[] velocity\nfloat64[] effort\n" + _deps(*_STD),
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n"
    + _deps(
        (
            "geometry_msgs/TransformStamped",
            "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        ),
        *_STD,
        ("geometry_msgs/Transform", "Vector3 translation\nQuaternion rotation\n"),
        ("geometry_msgs/Vector3", _VEC3),
        ("geometry_msgs/Quaternion", _QUAT),
    ),  # fmt: skip
    "visualization_msgs/msg/MarkerArray": "Marker[] markers\n"
    + _deps(
        (
            "visualization_msgs/Marker",
            "int32 CYLINDER=3\nint32 ADD=0\nstd_msgs/Header header\nstring ns\nint32 id\n"
            "int32 type\nint32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\n"
            "std_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\n"
            "geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring text\n"
            "string mesh_resource\nbool mesh_use_embedded_materials\n",
        ),
        *_STD,
        ("geometry_msgs/Pose", _POSE),
        ("geometry_msgs/Point", _VEC3),
        ("geometry_msgs/Quaternion", _QUAT),
        ("geometry_msgs/Vector3", _VEC3),
        ("std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"),
        ("builtin_interfaces/Duration", _TIME),
    ),  # fmt: skip
    "std_msgs/msg/Float64": "float64 data\n",
}

_DTYPES = {"i": "<i4", "I": "<u4", "d": "<f8", "f": "<f4", "?": "u1"}


class Layout:
    """The CDR layout of one message type with fixed strings and sequence lengths.

    Fields are appended in the message's order (CDR aligns each primitive to its size,
    counted from after the 4-byte encapsulation header); a named field is filled per
    message by :meth:`encode`, the others keep the value given here.
    """

    def __init__(self) -> None:
        self.buf = bytearray()
        self.fields: dict[str, tuple[int, str]] = {}

    def put(self, fmt: str, value: float | int = 0, name: str | None = None) -> Layout:
        """Append a primitive (``struct`` format ``i``, ``I``, ``d``, ``f``, ``?``)."""
        size = struct.calcsize("<" + fmt)
        self.buf += b"\0" * (-len(self.buf) % size)
        if name is not None:
            self.fields[name] = (len(self.buf), fmt)
        self.buf += struct.pack("<" + fmt, value)
        return self

    def string(self, text: str) -> Layout:
        """Append a string (its length with the NUL, the bytes, the NUL)."""
        raw = text.encode() + b"\0"
        self.put("I", len(raw))
        self.buf += raw
        return self

    def header(self, frame: str, prefix: str = "") -> Layout:
        """Append a ``std_msgs/Header`` whose stamp is filled per message."""
        return self.put("i", 0, f"{prefix}sec").put("I", 0, f"{prefix}nanosec").string(frame)

    def doubles(self, prefix: str, names: str) -> Layout:
        """Append float64 fields named ``prefix + c`` for each character ``c`` of ``names``."""
        for c in names:
            self.put("d", 0.0, prefix + c)
        return self

    def encode(self, n: int, values: dict[str, np.ndarray | float]) -> np.ndarray:
        """``n`` messages, ``(n, size)`` bytes, with the named fields from ``values``
        (arrays of ``n`` or scalars); a stamp is given as ``"sec"``/``"nanosec"``."""
        body = np.frombuffer(bytes(self.buf), dtype=np.uint8)
        out = np.empty((n, 4 + body.size), dtype=np.uint8)
        out[:, :4] = (0, 1, 0, 0)  # CDR, little-endian
        out[:, 4:] = body
        for name, val in values.items():
            off, fmt = self.fields[name]
            dt = np.dtype(_DTYPES[fmt])
            col = np.broadcast_to(np.asarray(val, dtype=dt), (n,))
            out[:, 4 + off : 4 + off + dt.itemsize] = (
                np.ascontiguousarray(col).view(np.uint8).reshape(n, dt.itemsize)
            )
        return out


def _pose_layout(frame: str) -> Layout:
    return Layout().header(frame).doubles("p", "xyz").doubles("q", "xyzw")


def _twist(lay: Layout) -> Layout:
    return lay.doubles("l", "xyz").doubles("a", "xyz")


def _joint_layout(frame: str) -> Layout:
    lay = Layout().header(frame).put("I", 2).string("wheel_right").string("wheel_left")
    return lay.put("I", 0).put("I", 0).put("I", 2).doubles("e", "rl")


def _tf_layout(frames: list[str]) -> Layout:
    lay = Layout().put("I", len(frames))
    for i, f in enumerate(frames):
        lay.header("map", f"{i}.").string(f)
        lay.doubles(f"{i}.t", "xyz").doubles(f"{i}.q", "xyzw")
    return lay


def _markers_layout(specs: list[tuple[str, str, int, tuple[float, float, float, float]]]) -> Layout:
    """Cylinders ``(frame, ns, id, rgba)``; centre ``{i}.px``/``{i}.py``, diameter ``{i}.d``."""
    lay = Layout().put("I", len(specs))
    for i, (frame, ns, ident, rgba) in enumerate(specs):
        lay.header(frame, f"{i}.").string(ns).put("i", ident).put("i", 3).put("i", 0)
        lay.doubles(f"{i}.p", "xyz").doubles(f"{i}.q", "xyzw")
        lay.put("d", 0.0, f"{i}.d").put("d", 0.0, f"{i}.e").put("d", 0.0, f"{i}.h")
        for c in rgba:
            lay.put("f", c)
        lay.put("i", 0).put("I", 0)  # lifetime 0: until replaced
        lay.put("?", frame != "map")  # frame_locked: a range moves with its robot
        lay.put("I", 0).put("I", 0).string("").string("").put("?", False)
    return lay


def _stamps(t: np.ndarray, prefix: str = "") -> dict[str, np.ndarray]:
    ns = np.round(t * 1e9).astype(np.int64)
    return {f"{prefix}sec": ns // 10**9, f"{prefix}nanosec": ns % 10**9}


def _frame(name: str) -> str:
    return str(name).replace(" ", "_")


def _ranges(ds) -> tuple[float | None, float | None]:
    """The pursuers' sensing ranges ``d_range``, ``r_obs`` (m) of the game's scenario."""
    text = ds.attrs.get("scenario_toml")
    if not text:
        return None, None
    from .scenario_file import loads

    ctrl = getattr(loads(text), "controller", None)
    d = getattr(ctrl, "d_range", None)
    r = getattr(ctrl, "r_obs", None)
    ok = [float(v) if v is not None and np.isfinite(v) else None for v in (d, r)]
    return ok[0], ok[1]


def _messages(ds, block: int) -> Iterator[list[tuple[str, str, np.ndarray, np.ndarray]]]:
    """Per block of ``block`` samples, in time order: ``(topic, schema, log times ns (n,),
    messages (n, size))`` for each topic."""
    t_all = np.asarray(ds["time"].values, dtype=np.float64)
    names = [str(n) for n in ds["robot"].values]
    frames = [_frame(n) for n in names]
    roles = [str(r) for r in ds["role"].values]
    pursuers = [i for i, r in enumerate(roles) if r == "pursuer"]
    cols = {k: np.asarray(ds[k].values, dtype=np.float64) for k in (
        "x", "y", "theta", "v", "omega", "command_vx", "command_vy", "tau_r", "tau_l")}  # fmt: skip
    finite = np.all(np.isfinite(cols["x"]) & np.isfinite(cols["y"]), axis=1)
    n_t = int(np.argmin(finite)) if not finite.all() else t_all.size
    n_o = ds.sizes.get("obstacle", 0)
    empty = np.zeros((t_all.size, 0))
    ox, oy, rad = empty, empty, np.zeros(0)
    moving = False
    if n_o:
        ox = np.asarray(ds["obstacle_x"].values, dtype=np.float64)
        oy = np.asarray(ds["obstacle_y"].values, dtype=np.float64)
        rad = np.asarray(ds["obstacle_radius"].values, dtype=np.float64)
        moving = bool(np.any(ox != ox[:1]) or np.any(oy != oy[:1]))
    target = np.asarray(ds["target"].values) if "target" in ds else None
    evaders = [i for i, r in enumerate(roles) if r == "evader"]
    d_range, r_obs = _ranges(ds)
    poses = [_pose_layout("map") for _ in frames]
    twists = [_twist(Layout().header(f)) for f in frames]
    cmd = _twist(Layout())
    joints = [_joint_layout(f) for f in frames]
    tf = _tf_layout(frames)
    scalar = Layout().put("d", 0.0, "data")
    obs_lay = (
        _markers_layout([("map", "obstacles", o, (0.45, 0.45, 0.45, 0.8)) for o in range(n_o)])
        if n_o else None
    )  # fmt: skip
    range_specs = []
    for i in pursuers:
        for ns, r, rgba in (("d_range", d_range, (0.1, 0.4, 0.9, 0.08)),
                            ("r_obs", r_obs, (0.9, 0.3, 0.1, 0.08))):  # fmt: skip
            if r is not None:
                range_specs.append((frames[i], ns, i, rgba, r))
    range_lay = _markers_layout([s[:4] for s in range_specs]) if range_specs else None
    # once a second, and at the first sample, for what does not change
    dt = float(t_all[1] - t_all[0]) if t_all.size > 1 else 1.0
    every = max(1, int(round(1.0 / dt)))

    def one_block(lo: int, hi: int):
        n = hi - lo
        t = t_all[lo:hi]
        log = np.round(t * 1e9).astype(np.int64)
        st = _stamps(t)
        for i, f in enumerate(frames):
            th = cols["theta"][lo:hi, i]
            qz, qw = np.sin(th / 2), np.cos(th / 2)
            yield (
                f"/{f}/pose",
                "geometry_msgs/msg/PoseStamped",
                log,
                poses[i].encode(
                    n,
                    {
                        **st,
                        "px": cols["x"][lo:hi, i],
                        "py": cols["y"][lo:hi, i],
                        "qz": qz,
                        "qw": qw,
                    },
                ),
            )
            yield (
                f"/{f}/twist",
                "geometry_msgs/msg/TwistStamped",
                log,
                twists[i].encode(
                    n, {**st, "lx": cols["v"][lo:hi, i], "az": cols["omega"][lo:hi, i]}
                ),
            )
            ux, uy = cols["command_vx"][lo:hi, i], cols["command_vy"][lo:hi, i]
            c, s = np.cos(th), np.sin(th)
            yield (
                f"/{f}/cmd_vel",
                "geometry_msgs/msg/Twist",
                log,
                cmd.encode(n, {"lx": c * ux + s * uy, "ly": -s * ux + c * uy}),
            )
            yield (
                f"/{f}/wheel_torque",
                "sensor_msgs/msg/JointState",
                log,
                joints[i].encode(
                    n, {**st, "er": cols["tau_r"][lo:hi, i], "el": cols["tau_l"][lo:hi, i]}
                ),
            )
        vals: dict = {}
        for i in range(len(frames)):
            th = cols["theta"][lo:hi, i]
            vals.update(_stamps(t, f"{i}."))
            vals.update({f"{i}.tx": cols["x"][lo:hi, i], f"{i}.ty": cols["y"][lo:hi, i],
                         f"{i}.qz": np.sin(th / 2), f"{i}.qw": np.cos(th / 2)})  # fmt: skip
        yield "/tf", "tf2_msgs/msg/TFMessage", log, tf.encode(n, vals)
        x, y = cols["x"][lo:hi], cols["y"][lo:hi]
        for i in pursuers:
            if target is None or not evaders:
                break
            e = np.asarray(target[lo:hi, i], dtype=np.int64)
            row = np.asarray(evaders)[np.clip(e, 0, len(evaders) - 1)]
            d = np.hypot(x[np.arange(n), row] - x[:, i], y[np.arange(n), row] - y[:, i])
            yield (
                f"/metrics/{frames[i]}/distance_to_target_m",
                "std_msgs/msg/Float64",
                log,
                (scalar.encode(n, {"data": d})),
            )
        if len(pursuers) > 1:
            px, py = x[:, pursuers], y[:, pursuers]
            dd = np.hypot(px[:, :, None] - px[:, None, :], py[:, :, None] - py[:, None, :])
            dd[:, np.arange(len(pursuers)), np.arange(len(pursuers))] = np.inf
            yield (
                "/metrics/min_pursuer_pursuer_m",
                "std_msgs/msg/Float64",
                log,
                scalar.encode(n, {"data": dd.min(axis=(1, 2))}),
            )
        if n_o and pursuers:
            px, py = x[:, pursuers], y[:, pursuers]
            gap = np.hypot(px[:, :, None] - ox[lo:hi, None, :], py[:, :, None] - oy[lo:hi, None, :])
            gap -= rad[None, None, :]
            yield (
                "/metrics/min_obstacle_clearance_m",
                "std_msgs/msg/Float64",
                log,
                (scalar.encode(n, {"data": gap.min(axis=(1, 2))})),
            )
        pick = np.arange(lo, hi) if moving else np.arange(lo + (-lo % every), hi, every)
        if obs_lay is not None and pick.size:
            m = pick.size
            vals = {}
            for o in range(n_o):
                vals.update(_stamps(t_all[pick], f"{o}."))
                vals.update({f"{o}.px": ox[pick, o], f"{o}.py": oy[pick, o], f"{o}.qw": 1.0,
                             f"{o}.d": 2 * rad[o], f"{o}.e": 2 * rad[o], f"{o}.h": 0.3})  # fmt: skip
            logp = np.round(t_all[pick] * 1e9).astype(np.int64)
            yield "/obstacles", "visualization_msgs/msg/MarkerArray", logp, obs_lay.encode(m, vals)
        pick = np.arange(lo + (-lo % every), hi, every)
        if range_lay is not None and pick.size:
            vals = {}
            for j, (*_, r) in enumerate(range_specs):
                vals.update(_stamps(t_all[pick], f"{j}."))
                vals.update({f"{j}.qw": 1.0, f"{j}.d": 2 * r, f"{j}.e": 2 * r, f"{j}.h": 0.02})
            logp = np.round(t_all[pick] * 1e9).astype(np.int64)
            yield (
                "/sensing_ranges",
                "visualization_msgs/msg/MarkerArray",
                logp,
                (range_lay.encode(pick.size, vals)),
            )

    for lo in range(0, n_t, block):
        yield list(one_block(lo, min(lo + block, n_t)))


def _fill(ds, fh: BinaryIO, block: int) -> None:
    from mcap.writer import Writer

    from . import __version__
    from ._output import MCAP_LIBRARY

    writer = Writer(fh)
    writer.start(profile="ros2", library=f"{MCAP_LIBRARY}{__version__}")
    schemas: dict[str, int] = {}
    channels: dict[str, int] = {}
    for items in _messages(ds, block):
        _write_block(writer, items, schemas, channels)
    writer.finish()


def _write_block(writer, items: list, schemas: dict, channels: dict) -> None:
    """One block's messages, in log-time order (readers and ``ros2 bag play`` replay in
    that order; a chunk then covers a short span of the game); stable: topics in the
    order given."""
    for topic, schema, *_ in items:
        if schema not in schemas:
            schemas[schema] = writer.register_schema(schema, "ros2msg", SCHEMAS[schema].encode())
        if topic not in channels:
            channels[topic] = writer.register_channel(topic, "cdr", schemas[schema])
    if not items:
        return
    keys = np.concatenate([it[2] for it in items])
    which = np.concatenate([np.full(it[2].size, j) for j, it in enumerate(items)])
    pos = np.concatenate([np.arange(it[2].size) for it in items])
    order = np.lexsort((which, keys))
    cids = [channels[it[0]] for it in items]
    blobs = [it[3].tobytes() for it in items]
    sizes = [it[3].shape[1] for it in items]
    add = writer.add_message
    for j, k, log in zip(which[order].tolist(), pos[order].tolist(), keys[order].tolist(),
                         strict=True):  # fmt: skip
        n = sizes[j]
        add(cids[j], log, blobs[j][k * n : (k + 1) * n], log)


def write_mcap(source, path: str | Path | None = None, *, block: int = 2000) -> Path:
    """Write a recorded game as an MCAP file of ROS 2 messages (the topics: module docstring).

    Parameters
    ----------
    source : str, Path or xarray.Dataset
        A ``trajectory.nc``, a ``mesc run`` folder holding one, or the dataset itself
        (:func:`mesc.trajectory.to_dataset`'s layout).
    path : str or Path, optional
        Output file; default ``trajectory.mcap`` beside the trajectory file.  An existing
        file is replaced only if mesc wrote it.
    block : int
        Samples encoded at a time (the memory used is about ``block`` samples' messages).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ._output import MCAP_NAME, check_file_out, is_mesc_mcap, write_streamed
    from .trajectory import trajectory_source

    ds, out, read = trajectory_source(source, MCAP_NAME, path)
    check_file_out(out, "MCAP", is_mesc_mcap, "mesc did not write it; name another file", read,
                   "exported")  # fmt: skip
    try:
        write_streamed(out, lambda fh: _fill(ds, fh, block))
    except OSError as exc:
        raise OutputError(f"{str(out)!r}: cannot write the MCAP file ({exc.strerror})") from None
    return out
