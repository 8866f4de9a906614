#!/usr/bin/env python3
"""Write robot recordings with third-party ("peer") writers, plus a manifest.

Usage: ``make_fixtures.py OUTDIR``

The Rust reader of this project is checked against files it did not write
itself.  This script produces them with the reference writers of the
ecosystem:

* ``mcap-ros2-support`` (ROS 2 / CDR MCAP, several chunk layouts),
* ``mcap-ros1-support`` (ROS 1 MCAP, serialized by the vendored genpy),
* ``rosbags`` (ROS 1 ``.bag`` v2.0 uncompressed / bz2 / lz4, and a ROS 2
  rosbag2 bag with MCAP storage, serialized by the rosbags typestore),

and writes ``OUTDIR/manifest.json`` saying exactly what every file must
decode to: per file its writer, format, layout, message count, first/last
log time and topics, plus an ``expect`` object for every message (the
``kind`` shapes are built by the message builders below; ``main`` writes the
file entries).  ``read_check.py`` reads everything back with the peers' own
readers and verifies the manifest.

Every message is first built once as a writer-neutral Python structure
("neutral message": nested dicts in ROS 2 field naming, numpy arrays for
numeric arrays) together with its manifest expectation, computed from the
very same numpy values that are serialized.  Small converters then turn the
neutral message into what each writer wants (plain dicts for
mcap-ros2-support, genpy objects for mcap-ros1-support, typestore dataclasses
for rosbags).

The output is deterministic: fixed seeds, fixed timestamps, no wall-clock
time anywhere, so two runs produce byte-identical files.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
import platform
import shutil
import sys
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_ros1._vendor.genpy import dynamic as genpy_dynamic
from mcap_ros1._vendor.genpy.rostime import Time as GenpyTime
from mcap_ros1.writer import Writer as Ros1McapWriter
from mcap_ros2.writer import Writer as Ros2McapWriter
from mcap_ros2.writer import _library_identifier as ros2_library_identifier
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.base import Nodetype

# --------------------------------------------------------------------------
# Constants
# --------------------------------------------------------------------------

#: Log time of the first message of the first file (2023-11-14T22:13:20Z).
T0_NS = 1_700_000_000_000_000_000

#: Packages whose versions go into the manifest (and requirements.txt).
PACKAGES = ["mcap", "mcap-ros2-support", "mcap-ros1-support", "rosbags", "numpy", "zstandard", "lz4"]

#: sensor_msgs/PointField datatype codes -> numpy type characters.
INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)
POINTFIELD_DTYPE = {INT8: "i1", UINT8: "u1", INT16: "i2", UINT16: "u2",
                    INT32: "i4", UINT32: "u4", FLOAT32: "f4", FLOAT64: "f8"}

#: The custom type of the "unknown schema" topic, and its made-up definition
#: (comments, constants, a default value, bounded string / sequence, a fixed
#: array and a nested custom type, so a schema parser meets all of them).
WEIRD_TYPE = "sitescan_test/msg/Weird"
WEIRD_MSGDEF = """\
# A made-up message type that no reader ships a decoder for.
uint8 MODE_IDLE=0
uint8 MODE_SCAN=1
string TAG="weird"   # string constant
std_msgs/Header header
uint8 mode 1         # field with a default value
string<=16 label
float32[3] gains
int64[] counters
sitescan_test/Inner[<=4] inners
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: sitescan_test/Inner
# nested helper type
float64 value
bool flag
string name
"""

# Typestores: ROS 2 definitions (Humble) and ROS 1 definitions (Noetic).  The
# Noetic store of rosbags lacks tf2_msgs/TFMessage, so it is registered here
# (its md5 comes out as the real 94810edda583a504dfda3829e70d7eec).
TS2 = get_typestore(Stores.ROS2_HUMBLE)
TS1 = get_typestore(Stores.ROS1_NOETIC)
TS1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))


def ros1_name(ros2_type: str) -> str:
    """``sensor_msgs/msg/Imu`` -> ``sensor_msgs/Imu``."""
    return ros2_type.replace("/msg/", "/")


def seed_of(*parts: str) -> int:
    """Stable seed from strings (Python's hash() is salted per process)."""
    return zlib.crc32("|".join(parts).encode())


def f32(v: float) -> float:
    """Round to the nearest float32 and return it as a Python float."""
    return float(np.float32(v))


def num(v: float) -> float | str:
    """Manifest encoding of a float that may be NaN/inf."""
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return float(v)


# --------------------------------------------------------------------------
# Neutral message builders.  Each returns (neutral message, expect dict).
# --------------------------------------------------------------------------

def time_msg(ns: int) -> dict:
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def header(seq: int, stamp_ns: int, frame_id: str) -> dict:
    # "seq" only exists in ROS 1; the ROS 2 converters ignore it.
    return {"seq": seq, "stamp": time_msg(stamp_ns), "frame_id": frame_id}


def yaw_quat(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


def vec3(v) -> dict:
    return {"x": v[0], "y": v[1], "z": v[2]}


def quat(q) -> dict:
    return {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}


def rnd3(rng, lo=-5.0, hi=5.0) -> list[float]:
    return [round(float(x), 6) for x in rng.uniform(lo, hi, 3)]


@dataclass
class CloudField:
    name: str
    offset: int
    datatype: int


def build_cloud(rng, seq, stamp_ns, frame_id, fields: list[CloudField], values: dict[str, np.ndarray],
                width, height, point_step, row_step=None, big_endian=False, is_dense=True,
                data_len=None):
    """Serialize per-point ``values`` (native-dtype arrays, row-major) into a PointCloud2.

    Bytes not covered by a field (point padding, row padding) are filled with
    non-zero garbage so that a reader using a wrong offset reads nonsense.
    ``data_len`` truncates/extends the data (only for the bad-cloud fixture).
    """
    row_step = width * point_step if row_step is None else row_step
    data = rng.integers(1, 256, size=row_step * height, dtype=np.uint8)
    order = ">" if big_endian else "<"
    for f in fields:
        dt = np.dtype(POINTFIELD_DTYPE[f.datatype]).newbyteorder(order)
        raw = np.ascontiguousarray(values[f.name].astype(dt)).view(np.uint8).reshape(-1, dt.itemsize)
        for idx in range(width * height):
            r, c = divmod(idx, width)
            pos = r * row_step + c * point_step + f.offset
            data[pos:pos + dt.itemsize] = raw[idx]
    if data_len is not None:
        data = np.resize(data, data_len)
    msg = {
        "header": header(seq, stamp_ns, frame_id),
        "height": height, "width": width,
        "fields": [{"name": f.name, "offset": f.offset, "datatype": f.datatype, "count": 1} for f in fields],
        "is_bigendian": big_endian, "point_step": point_step, "row_step": row_step,
        "data": data, "is_dense": is_dense,
    }
    return msg, expect_cloud(stamp_ns, frame_id, width, height, values)


def expect_cloud(stamp_ns, frame_id, width, height, values):
    """Points a correct reader returns: non-finite points dropped, memory order."""
    n = width * height
    x, y, z = (values[k].astype(np.float64) if n else np.zeros(0) for k in "xyz")
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    idx = [i for i in range(n) if keep[i]]
    if "t" in values:  # UINT32 nanoseconds
        time_s = [int(values["t"][i]) / 1e9 for i in idx]
    elif "time" in values or "timestamp" in values:  # float seconds
        tv = values["time"] if "time" in values else values["timestamp"]
        time_s = [float(tv[i]) for i in idx]
    else:
        time_s = None
    return {
        "kind": "pointcloud", "stamp_ns": stamp_ns, "frame_id": frame_id,
        "width": width, "height": height,
        "points": [[float(x[i]), float(y[i]), float(z[i])] for i in idx],
        "intensity": [float(values["intensity"][i]) for i in idx] if "intensity" in values else None,
        "time_s": time_s,
        "ring": [int(values["ring"][i]) for i in idx] if "ring" in values else None,
    }


def xyz_values(rng, n, dtype="f4", lo=-20.0, hi=20.0):
    return {k: rng.uniform(lo, hi, n).astype(dtype) for k in "xyz"}


def cloud_simple(rng, i, stamp_ns):
    """Dense x,y,z,intensity float32, packed (point_step 16)."""
    n = 24
    v = xyz_values(rng, n)
    v["intensity"] = rng.uniform(0, 255, n).astype("f4")
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("intensity", 12, FLOAT32)]
    return build_cloud(rng, i, stamp_ns, "lidar", f, v, n, 1, 16)


def cloud_padded(rng, i, stamp_ns):
    """Float32 x,y,z @0/4/8, intensity @16, point_step 32; garbage padding; one +inf point."""
    n = 10
    v = xyz_values(rng, n)
    v["y"][3 + i] = np.inf
    v["intensity"] = rng.uniform(0, 100, n).astype("f4")
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("intensity", 16, FLOAT32)]
    return build_cloud(rng, i, stamp_ns, "lidar_padded", f, v, n, 1, 32, is_dense=False)


def cloud_bigendian(rng, i, stamp_ns):
    """is_bigendian: f32 x,y,z,intensity, u16 ring @16, f32 time @20 (point_step 24); one NaN point."""
    n = 12
    v = xyz_values(rng, n)
    for k in "xyz":
        v[k][5] = np.nan
    v["intensity"] = rng.uniform(0, 1000, n).astype("f4")
    v["ring"] = (np.arange(n) % 4 + 300).astype("u2")  # > 255 so both bytes matter
    v["time"] = (np.arange(n) * 0.001 + 0.0005).astype("f4")
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("intensity", 12, FLOAT32), CloudField("ring", 16, UINT16), CloudField("time", 20, FLOAT32)]
    return build_cloud(rng, i, stamp_ns, "lidar_be", f, v, n, 1, 24, big_endian=True, is_dense=False)


def cloud_alltypes(rng, i, stamp_ns):
    """Every PointField datatype: f64 xyz, u16 intensity, u8 ring, u32 t, unused i8/i16/i32/f32."""
    w, h = 4, 2
    n = w * h
    v = xyz_values(rng, n, "f8")
    v["intensity"] = rng.integers(0, 65535, n).astype("u2")
    v["ring"] = (np.arange(n) // w + 7).astype("u1")
    v["flags"] = rng.integers(-128, 127, n).astype("i1")
    v["label"] = rng.integers(-30000, 30000, n).astype("i2")
    v["t"] = (np.arange(n) * 1_234_567 + 89).astype("u4")
    v["id"] = rng.integers(-2**31, 2**31 - 1, n).astype("i4")
    v["snr"] = rng.uniform(-5, 50, n).astype("f4")
    f = [CloudField("x", 0, FLOAT64), CloudField("y", 8, FLOAT64), CloudField("z", 16, FLOAT64),
         CloudField("intensity", 24, UINT16), CloudField("ring", 26, UINT8), CloudField("flags", 27, INT8),
         CloudField("label", 28, INT16), CloudField("t", 32, UINT32), CloudField("id", 36, INT32),
         CloudField("snr", 40, FLOAT32)]
    return build_cloud(rng, i, stamp_ns, "lidar_all", f, v, w, h, 48)


def cloud_ouster(rng, i, stamp_ns):
    """Ouster-like organized 4x8 cloud, point_step 48, is_dense false, NaN points."""
    w, h = 8, 4
    n = w * h
    v = xyz_values(rng, n, lo=-50, hi=50)
    for p in [1, 9, 10, 22, 31 - i]:
        for k in "xyz":
            v[k][p] = np.nan
    v["intensity"] = rng.uniform(0, 3000, n).astype("f4")
    v["t"] = np.tile(np.arange(w) * 3_125_000, h).astype("u4")  # per column, like the OS sensors
    v["reflectivity"] = rng.integers(0, 65535, n).astype("u2")
    v["ring"] = np.repeat(np.arange(h), w).astype("u2")
    v["ambient"] = rng.integers(0, 65535, n).astype("u2")
    v["range"] = rng.integers(0, 120_000, n).astype("u4")
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("intensity", 16, FLOAT32), CloudField("t", 20, UINT32),
         CloudField("reflectivity", 24, UINT16), CloudField("ring", 26, UINT16),
         CloudField("ambient", 28, UINT16), CloudField("range", 32, UINT32)]
    return build_cloud(rng, i, stamp_ns, "os_sensor", f, v, w, h, 48, is_dense=False)


def cloud_rowpad(rng, i, stamp_ns):
    """row_step (140) > width*point_step (5*24); f32 xyz, f64 ``timestamp`` @16, no intensity."""
    w, h = 5, 3
    n = w * h
    v = xyz_values(rng, n)
    v["timestamp"] = (np.arange(n) * 0.0125).astype("f8")
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("timestamp", 16, FLOAT64)]
    return build_cloud(rng, i, stamp_ns, "lidar_rowpad", f, v, w, h, 24, row_step=140)


def cloud_empty(rng, i, stamp_ns):
    """width 0: no points at all, but the usual fields."""
    v = {k: np.zeros(0, "f4") for k in ["x", "y", "z", "intensity"]}
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("intensity", 12, FLOAT32)]
    return build_cloud(rng, i, stamp_ns, "lidar", f, v, 0, 1, 16)


def cloud_bad(rng, i, stamp_ns):
    """data length (100) disagrees with row_step*height (160)."""
    n = 10
    v = xyz_values(rng, n)
    v["intensity"] = np.ones(n, "f4")
    f = [CloudField("x", 0, FLOAT32), CloudField("y", 4, FLOAT32), CloudField("z", 8, FLOAT32),
         CloudField("intensity", 12, FLOAT32)]
    msg, _ = build_cloud(rng, i, stamp_ns, "lidar", f, v, n, 1, 16, data_len=100)
    return msg, {"kind": "error", "contains": "PointCloud2"}


def imu(rng, i, stamp_ns):
    o = yaw_quat(0.1 * i + 0.3)
    av, la = rnd3(rng, -1, 1), rnd3(rng, -10, 10)
    msg = {"header": header(i, stamp_ns, "imu_link"), "orientation": quat(o),
           "orientation_covariance": np.full(9, 0.01), "angular_velocity": vec3(av),
           "angular_velocity_covariance": np.full(9, 0.02), "linear_acceleration": vec3(la),
           "linear_acceleration_covariance": np.full(9, 0.03)}
    return msg, {"kind": "imu", "stamp_ns": stamp_ns, "frame_id": "imu_link", "orientation": o,
                 "angular_velocity": av, "linear_acceleration": la}


def laser_scan(rng, i, stamp_ns):
    n = 16
    amin, amax = f32(-math.pi / 2), f32(math.pi / 2)
    inc = f32((amax - amin) / (n - 1))
    ranges = rng.uniform(0.2, 25.0, n).astype("f4")
    ranges[[2, 7]] = np.nan
    ranges[[4, 11]] = np.inf
    ranges[9] = 0.0
    inten = rng.uniform(0, 1000, n).astype("f4")
    msg = {"header": header(i, stamp_ns, "laser"), "angle_min": amin, "angle_max": amax,
           "angle_increment": inc, "time_increment": f32(1e-4), "scan_time": f32(0.1),
           "range_min": f32(0.1), "range_max": f32(30.0), "ranges": ranges, "intensities": inten}
    return msg, {"kind": "laser_scan", "stamp_ns": stamp_ns, "frame_id": "laser", "angle_min": amin,
                 "angle_max": amax, "angle_increment": inc, "range_min": f32(0.1), "range_max": f32(30.0),
                 "ranges": [num(float(r)) for r in ranges], "intensities": [float(x) for x in inten]}


def image(rng, i, stamp_ns):
    # Message 0: rgb8 8x6; message 1: mono16 4x3 big-endian.
    w, h, enc, step, big = (8, 6, "rgb8", 24, 0) if i % 2 == 0 else (4, 3, "mono16", 8, 1)
    data = rng.integers(0, 256, step * h, dtype=np.uint8)
    msg = {"header": header(i, stamp_ns, "camera"), "height": h, "width": w, "encoding": enc,
           "is_bigendian": big, "step": step, "data": data}
    return msg, {"kind": "image", "stamp_ns": stamp_ns, "frame_id": "camera", "width": w, "height": h,
                 "encoding": enc, "step": step, "is_bigendian": bool(big), "data_len": len(data),
                 "data_sum": int(data.sum(dtype=np.int64))}


def compressed_image(rng, i, stamp_ns):
    # Not real images: a JPEG/PNG-looking byte string of deterministic noise.
    fmt = "jpeg" if i % 2 == 0 else "png"
    head = b"\xff\xd8\xff\xe0" if fmt == "jpeg" else b"\x89PNG\r\n\x1a\n"
    body = bytes(rng.integers(0, 256, 300 + 17 * i, dtype=np.uint8))
    data = np.frombuffer(head + body + b"\xff\xd9", np.uint8)
    msg = {"header": header(i, stamp_ns, "camera"), "format": fmt, "data": data}
    return msg, {"kind": "compressed_image", "stamp_ns": stamp_ns, "frame_id": "camera", "format": fmt,
                 "data_len": len(data), "data_sum": int(data.sum(dtype=np.int64))}


def odometry(rng, i, stamp_ns):
    p, o = rnd3(rng, -100, 100), yaw_quat(0.25 * i - 1.0)
    lin, ang = rnd3(rng, -2, 2), rnd3(rng, -0.5, 0.5)
    msg = {"header": header(i, stamp_ns, "odom"), "child_frame_id": "base_link",
           "pose": {"pose": {"position": vec3(p), "orientation": quat(o)}, "covariance": np.eye(6).ravel() * 0.1},
           "twist": {"twist": {"linear": vec3(lin), "angular": vec3(ang)}, "covariance": np.eye(6).ravel() * 0.2}}
    return msg, {"kind": "odometry", "stamp_ns": stamp_ns, "frame_id": "odom", "child_frame_id": "base_link",
                 "position": p, "orientation": o, "linear": lin, "angular": ang}


def pose_stamped_parts(rng, seq, stamp_ns, frame_id, yaw):
    p, o = rnd3(rng), yaw_quat(yaw)
    msg = {"header": header(seq, stamp_ns, frame_id), "pose": {"position": vec3(p), "orientation": quat(o)}}
    return msg, {"stamp_ns": stamp_ns, "frame_id": frame_id, "position": p, "orientation": o}


def pose(rng, i, stamp_ns):
    msg, e = pose_stamped_parts(rng, i, stamp_ns, "map", 0.5 * i)
    return msg, {"kind": "pose", **e}


def path(rng, i, stamp_ns):
    parts = [pose_stamped_parts(rng, k, stamp_ns - (3 - k) * 10_000_000, "map", 0.2 * k + i) for k in range(3)]
    msg = {"header": header(i, stamp_ns, "map"), "poses": [m for m, _ in parts]}
    return msg, {"kind": "path", "stamp_ns": stamp_ns, "frame_id": "map", "poses": [e for _, e in parts]}


def occupancy_grid(rng, i, stamp_ns):
    w, h = 6, 4
    data = rng.choice(np.array([-1, 0, 100, 37, 75, 12], np.int8), w * h).astype(np.int8)
    data[:3] = [-1, 0, 100]  # make sure the interesting values are present
    res, origin, o = f32(0.05), [-1.5, -1.0, 0.0], yaw_quat(0.1 * i)
    msg = {"header": header(i, stamp_ns, "map"),
           "info": {"map_load_time": time_msg(stamp_ns - 10**9), "resolution": res, "width": w, "height": h,
                    "origin": {"position": vec3(origin), "orientation": quat(o)}},
           "data": data}
    return msg, {"kind": "occupancy_grid", "stamp_ns": stamp_ns, "frame_id": "map", "resolution": res,
                 "width": w, "height": h, "origin_position": origin, "origin_orientation": o,
                 "data": [int(x) for x in data]}


def tf(rng, i, stamp_ns):
    msgs, exps = [], []
    for k, (parent, child) in enumerate([("map", "odom"), ("odom", "base_link")]):
        st = stamp_ns + k * 1000
        t, r = rnd3(rng, -10, 10), yaw_quat(0.3 * i + k)
        msgs.append({"header": header(i, st, parent), "child_frame_id": child,
                     "transform": {"translation": vec3(t), "rotation": quat(r)}})
        exps.append({"stamp_ns": st, "parent": parent, "child": child, "translation": t, "rotation": r})
    return {"transforms": msgs}, {"kind": "tf", "transforms": exps}


def weird(rng, i, stamp_ns):
    msg = {"header": header(i, stamp_ns, "weird"), "mode": 1, "label": f"w{i}",
           "gains": np.array([0.5, 1.5, 2.5], "f4"), "counters": np.array([1, -2, 3 + i], "i8"),
           "inners": [{"value": 1.25 * k, "flag": k % 2 == 0, "name": f"in{k}"} for k in range(2)]}
    return msg, {"kind": "unknown"}


# --------------------------------------------------------------------------
# Topic sets and the message schedule
# --------------------------------------------------------------------------

@dataclass
class Topic:
    name: str
    type: str  # ROS 2 spelling; ROS 1 writers use ros1_name()
    count: int
    period_ms: int
    build: Callable


STANDARD = [
    Topic("/points", "sensor_msgs/msg/PointCloud2", 3, 100, cloud_simple),
    Topic("/imu", "sensor_msgs/msg/Imu", 6, 40, imu),
    Topic("/scan", "sensor_msgs/msg/LaserScan", 3, 90, laser_scan),
    Topic("/camera/image_raw", "sensor_msgs/msg/Image", 2, 120, image),
    Topic("/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage", 2, 120, compressed_image),
    Topic("/odom", "nav_msgs/msg/Odometry", 4, 60, odometry),
    Topic("/path", "nav_msgs/msg/Path", 2, 150, path),
    Topic("/map", "nav_msgs/msg/OccupancyGrid", 2, 170, occupancy_grid),
    Topic("/pose", "geometry_msgs/msg/PoseStamped", 3, 80, pose),
    Topic("/tf", "tf2_msgs/msg/TFMessage", 4, 50, tf),
]

CLOUD_PADDED = Topic("/cloud/padded", "sensor_msgs/msg/PointCloud2", 2, 110, cloud_padded)
CLOUD_BIGENDIAN = Topic("/cloud/bigendian", "sensor_msgs/msg/PointCloud2", 2, 105, cloud_bigendian)
CLOUD_VARIANTS = [
    CLOUD_PADDED,
    CLOUD_BIGENDIAN,
    Topic("/cloud/alltypes", "sensor_msgs/msg/PointCloud2", 2, 95, cloud_alltypes),
    Topic("/cloud/ouster", "sensor_msgs/msg/PointCloud2", 2, 100, cloud_ouster),
    Topic("/cloud/rowpad", "sensor_msgs/msg/PointCloud2", 1, 100, cloud_rowpad),
    Topic("/cloud/empty", "sensor_msgs/msg/PointCloud2", 1, 100, cloud_empty),
]
WEIRD = Topic("/weird", WEIRD_TYPE, 2, 130, weird)


@dataclass
class Event:
    topic: Topic
    index: int  # position among the topic's messages in log-time order
    log_ns: int
    msg: dict
    expect: dict


def schedule(file_name: str, topics: list[Topic], base_ns: int) -> list[Event]:
    """All messages of a file, sorted by log time, interleaved across topics."""
    events = []
    for k, t in enumerate(topics):
        rng = np.random.default_rng(seed_of(file_name, t.name))
        for i in range(t.count):
            # Odd per-topic offsets keep every log time unique.
            log_ns = base_ns + k * 3_217_011 + i * t.period_ms * 1_000_000
            stamp_ns = log_ns - 2_000_000 - 1013 * i  # header stamp a bit before log time
            msg, exp = t.build(rng, i, stamp_ns)
            events.append(Event(t, i, log_ns, msg, exp))
    events.sort(key=lambda e: e.log_ns)
    assert len({e.log_ns for e in events}) == len(events), "log times must be unique"
    return events


def shuffled(file_name: str, events: list[Event]) -> list[Event]:
    """A fixed, definitely-not-sorted write order."""
    rng = np.random.default_rng(seed_of(file_name, "write-order"))
    out = [events[i] for i in rng.permutation(len(events))]
    assert any(a.log_ns > b.log_ns for a, b in zip(out, out[1:]))
    return out


# --------------------------------------------------------------------------
# Converters from neutral messages to each writer's input
# --------------------------------------------------------------------------

def to_ros2_dict(v: Any) -> Any:
    """For mcap-ros2-support: uint8 arrays -> bytes, other arrays -> lists."""
    if isinstance(v, np.ndarray):
        return v.tobytes() if v.dtype == np.uint8 else v.tolist()
    if isinstance(v, dict):
        return {k: to_ros2_dict(x) for k, x in v.items()}
    if isinstance(v, list):
        return [to_ros2_dict(x) for x in v]
    return v


_GENPY_CLASSES: dict[str, dict[str, type]] = {}


def genpy_classes(ros2_type: str) -> dict[str, type]:
    """genpy classes (from mcap-ros1-support's vendored genpy) for a type and its deps."""
    if ros2_type not in _GENPY_CLASSES:
        text, _ = TS1.generate_msgdef(ros2_type, ros_version=1)
        _GENPY_CLASSES[ros2_type] = genpy_dynamic.generate_dynamic(ros1_name(ros2_type), text)
    return _GENPY_CLASSES[ros2_type]


def to_genpy(classes: dict[str, type], typename: str, d: dict) -> Any:
    """Build a genpy message of ROS 1 type ``typename`` from a neutral dict."""
    obj = classes[typename]()
    for slot, typ in zip(obj.__slots__, obj._slot_types):
        if slot not in d:
            continue  # keep genpy's default
        v, base = d[slot], typ.split("[")[0]
        if typ == "time":
            v = GenpyTime(v["sec"], v["nanosec"])
        elif "/" in base:  # nested message (or array of them)
            v = [to_genpy(classes, base, x) for x in v] if "[" in typ else to_genpy(classes, base, v)
        elif isinstance(v, np.ndarray):
            v = v.tobytes() if base == "uint8" else v.tolist()
        setattr(obj, slot, v)
    return obj


_BASE_DEFAULTS = {"string": "", "bool": False, "float32": 0.0, "float64": 0.0}


def to_rosbags(ts, typename: str, d: dict) -> Any:
    """Build a rosbags typestore dataclass of ``typename`` from a neutral dict."""
    kwargs = {}
    for name, desc in ts.fielddefs[typename][1]:
        v = d.get(name)
        if desc[0] == Nodetype.BASE:
            kwargs[name] = v if v is not None else _BASE_DEFAULTS.get(desc[1][0], 0)
        elif desc[0] == Nodetype.NAME:
            kwargs[name] = to_rosbags(ts, desc[1], v or {})
        else:  # ARRAY / SEQUENCE
            (subkind, subtype), size = desc[1]
            if subkind == Nodetype.BASE:
                dt = {"float32": "f4", "float64": "f8", "int8": "i1", "uint8": "u1", "int16": "i2",
                      "uint16": "u2", "int32": "i4", "uint32": "u4", "int64": "i8", "uint64": "u8",
                      "bool": "?"}[subtype[0]]
                arr = np.asarray(v if v is not None else np.zeros(size), dtype=dt)
                kwargs[name] = arr
            else:
                kwargs[name] = [to_rosbags(ts, subtype, x) for x in (v or [])]
    return ts.types[typename](**kwargs)


# --------------------------------------------------------------------------
# Writers
# --------------------------------------------------------------------------

class UnchunkedRos2Writer(Ros2McapWriter):
    """mcap-ros2-support's Writer does not expose ``use_chunking``; this
    subclass only swaps the underlying mcap Writer for an unchunked one."""

    def __init__(self, output):  # noqa: D107 - mirrors the parent constructor
        self._writer = McapWriter(output=output, use_chunking=False)
        self._encoders = {}
        self._channel_ids = {}
        self._writer.start(profile="ros2", library=ros2_library_identifier())
        self._finished = False


def write_mcap_ros2(path: Path, events: list[Event], **writer_args) -> None:
    with open(path, "wb") as f:
        w = UnchunkedRos2Writer(f) if writer_args.pop("unchunked", False) else Ros2McapWriter(f, **writer_args)
        schemas = {}
        for e in events:
            t = e.topic.type
            if t not in schemas:
                text = WEIRD_MSGDEF if t == WEIRD_TYPE else TS2.generate_msgdef(t, ros_version=2)[0]
                schemas[t] = w.register_msgdef(t, text)
            w.write_message(e.topic.name, schemas[t], to_ros2_dict(e.msg), log_time=e.log_ns,
                            publish_time=e.log_ns, sequence=e.index)
        w.finish()


def write_mcap_ros1(path: Path, events: list[Event], **writer_args) -> None:
    with open(path, "wb") as f:
        w = Ros1McapWriter(f, **writer_args)
        for e in events:
            classes = genpy_classes(e.topic.type)
            w.write_message(e.topic.name, to_genpy(classes, ros1_name(e.topic.type), e.msg),
                            log_time=e.log_ns, publish_time=e.log_ns, sequence=e.index)
        w.finish()


def write_bag1(path: Path, events: list[Event], compression=None, chunk_threshold=None) -> None:
    w = Bag1Writer(path)
    if compression is not None:
        w.set_compression(compression)
    if chunk_threshold is not None:
        w.chunk_threshold = chunk_threshold  # plain attribute of rosbags' writer
    with w:
        conns = {}
        for e in events:
            if e.topic.name not in conns:
                conns[e.topic.name] = w.add_connection(e.topic.name, e.topic.type, typestore=TS1)
            w.write(conns[e.topic.name], e.log_ns, TS1.serialize_ros1(to_rosbags(TS1, e.topic.type, e.msg),
                                                                       e.topic.type))


def write_rosbag2_mcap(path: Path, events: list[Event]) -> None:
    """rosbags' rosbag2 writer creates a folder; keep only its .mcap file."""
    with tempfile.TemporaryDirectory() as tmp:
        bagdir = Path(tmp) / path.stem  # the folder name becomes the .mcap name
        with Bag2Writer(bagdir, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {}
            for e in events:
                if e.topic.name not in conns:
                    conns[e.topic.name] = w.add_connection(e.topic.name, e.topic.type, typestore=TS2)
                w.write(conns[e.topic.name], e.log_ns,
                        TS2.serialize_cdr(to_rosbags(TS2, e.topic.type, e.msg), e.topic.type))
        assert (bagdir / "metadata.yaml").exists()
        shutil.copyfile(bagdir / f"{path.stem}.mcap", path)


# --------------------------------------------------------------------------
# Fixture table and manifest
# --------------------------------------------------------------------------

def version(pkg: str) -> str:
    return importlib.metadata.version(pkg)


@dataclass
class Fixture:
    file: str
    writer: str
    format: str
    message_encoding: str
    layout: str
    topics: list[Topic]
    write: Callable[[Path, list[Event]], None]
    out_of_order: bool = False
    ros1: bool = False


def fixtures() -> list[Fixture]:
    r2 = f"mcap-ros2-support {version('mcap-ros2-support')} (mcap {version('mcap')})"
    r1 = f"mcap-ros1-support {version('mcap-ros1-support')} (mcap {version('mcap')})"
    rb = f"rosbags {version('rosbags')}"
    allv = STANDARD + CLOUD_VARIANTS
    some = STANDARD + [CLOUD_PADDED, CLOUD_BIGENDIAN]
    return [
        Fixture("ros2_zstd.mcap", r2, "mcap", "cdr",
                "chunked zstd (1 MiB chunks, one chunk), summary, statistics; written in log-time order; "
                "includes the unknown-schema topic /weird",
                allv + [WEIRD], lambda p, ev: write_mcap_ros2(p, ev, compression=CompressionType.ZSTD)),
        Fixture("ros2_lz4_small_chunks.mcap", r2, "mcap", "cdr",
                "chunked lz4, chunk_size 512 bytes (many small chunks with overlapping time ranges), "
                "summary; written OUT of log-time order",
                some, lambda p, ev: write_mcap_ros2(p, ev, compression=CompressionType.LZ4, chunk_size=512),
                out_of_order=True),
        Fixture("ros2_unchunked.mcap", r2, "mcap", "cdr",
                "unchunked (use_chunking=False: messages at top level, no chunk/message indexes), "
                "summary with schemas/channels/statistics; written OUT of log-time order",
                allv, lambda p, ev: write_mcap_ros2(p, ev, unchunked=True), out_of_order=True),
        Fixture("ros2_uncompressed_chunks.mcap", r2, "mcap", "cdr",
                "chunked, compression none (chunk_size 4096), summary; written in log-time order",
                allv, lambda p, ev: write_mcap_ros2(p, ev, compression=CompressionType.NONE, chunk_size=4096)),
        Fixture("ros1_lz4.mcap", r1, "mcap", "ros1",
                "ros1 profile, ros1msg schemas, chunked lz4 (chunk_size 4096), summary; log-time order",
                allv, lambda p, ev: write_mcap_ros1(p, ev, compression=CompressionType.LZ4, chunk_size=4096),
                ros1=True),
        Fixture("ros1_plain.bag", rb, "bag", "ros1",
                "rosbag v2.0, chunks with compression 'none', chunk_threshold 4096 (several chunks), "
                "index at end; log-time order",
                allv, lambda p, ev: write_bag1(p, ev, chunk_threshold=4096), ros1=True),
        Fixture("ros1_bz2.bag", rb, "bag", "ros1",
                "rosbag v2.0, bz2 chunks, chunk_threshold 2048 (chunks overlap in time); written OUT of "
                "log-time order",
                some, lambda p, ev: write_bag1(p, ev, Bag1Writer.CompressionFormat.BZ2, 2048),
                out_of_order=True, ros1=True),
        Fixture("ros1_lz4.bag", rb, "bag", "ros1",
                "rosbag v2.0, lz4 chunks (one chunk, default 1 MiB threshold); log-time order",
                allv, lambda p, ev: write_bag1(p, ev, Bag1Writer.CompressionFormat.LZ4), ros1=True),
        Fixture("rosbags_ros2.mcap", rb + " rosbag2 (storage mcap, version 9)", "mcap", "cdr",
                "rosbag2 MCAP storage: one uncompressed chunk that also holds the schema/channel records, "
                "rosbag2 metadata record, summary; log-time order (bag folder's metadata.yaml not kept)",
                allv, write_rosbag2_mcap),
        Fixture("bad_cloud.mcap", r2, "mcap", "cdr",
                "chunked zstd; one PointCloud2 whose data length (100) != row_step*height (160)",
                [Topic("/cloud/bad", "sensor_msgs/msg/PointCloud2", 1, 100, cloud_bad)],
                lambda p, ev: write_mcap_ros2(p, ev, compression=CompressionType.ZSTD)),
    ]


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    out = Path(argv[1])
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for n, fx in enumerate(fixtures()):
        events = schedule(fx.file, fx.topics, T0_NS + n * 100 * 10**9)
        target = out / fx.file
        target.unlink(missing_ok=True)  # rosbags writers refuse to overwrite
        fx.write(target, shuffled(fx.file, events) if fx.out_of_order else events)
        topics = {}
        for t in fx.topics:
            topics[t.name] = {"type": ros1_name(t.type) if fx.ros1 else t.type, "count": t.count}
        entries.append({
            "file": fx.file, "writer": fx.writer, "format": fx.format,
            "message_encoding": fx.message_encoding, "layout": fx.layout,
            "message_count": len(events),
            "start_ns": min(e.log_ns for e in events), "end_ns": max(e.log_ns for e in events),
            "topics": topics,
            # Expectations for every message (they are small), in log-time order.
            "messages": [{"topic": e.topic.name, "index": e.index, "log_time_ns": e.log_ns, "expect": e.expect}
                         for e in events],
        })
    manifest = {
        "generator": {"python": platform.python_version(), "packages": {p: version(p) for p in PACKAGES}},
        "files": entries,
    }
    text = json.dumps(manifest, indent=1, allow_nan=False)  # NaN/inf must be strings
    (out / "manifest.json").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
