#!/usr/bin/env python3
"""Self-check of the peer fixtures: read them back with the peers' own readers.

Usage: ``read_check.py OUTDIR``  (OUTDIR as written by ``make_fixtures.py``)

Every MCAP file is read with the Python ``mcap`` reader and decoded with the
``mcap-ros2-support`` / ``mcap-ros1-support`` decoder factories; every ROS 1
``.bag`` is read with rosbags' ``AnyReader`` (types from the bag's own
connection records, md5 sums verified).  For each file the manifest's message
count, start/end log time, per-topic types and counts are checked, and every
message expectation is recomputed from the *decoded bytes* (point clouds are
unpacked here with an independent numpy reference decoder) and compared with
the manifest exactly.  A linear scan of each file (mcap's StreamReader, a
small raw record parser for bags) checks the indexed read and, for files
whose layout says "OUT of log-time order", that the messages really are
stored out of order.

Exits 1 on any mismatch, printing every problem found.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import denormalize_msgtype

POINTFIELD_DTYPE = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}

PROBLEMS: list[str] = []


def problem(msg: str) -> None:
    PROBLEMS.append(msg)
    print("MISMATCH:", msg)


# --------------------------------------------------------------------------
# Readers: each returns (topic -> type, [(topic, log_ns, decoded), ...])
# --------------------------------------------------------------------------

def read_mcap(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[Ros2DecoderFactory(), Ros1DecoderFactory()])
        summary = reader.get_summary()
        types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        msgs = [(ch.topic, m.log_time, dec)
                for _, ch, m, dec in reader.iter_decoded_messages(log_time_order=True)]
        stats = summary.statistics
        info = {"chunks": len(summary.chunk_indexes),
                "compression": sorted({c.compression for c in summary.chunk_indexes}),
                "stats_count": stats.message_count if stats else None}
    # Linear scan in storage order (chunks decompressed in place).
    with open(path, "rb") as f:
        file_order = [r.log_time for r in StreamReader(f).records if isinstance(r, Message)]
    info["file_order_sorted"] = file_order == sorted(file_order)
    info["linear_count"] = len(file_order)
    return types, msgs, info


def bag_records(buf: bytes):
    """Yield (header fields, data) of the ROS 1 bag records in ``buf``."""
    pos = 0
    while pos < len(buf):
        hlen = int.from_bytes(buf[pos:pos + 4], "little")
        hdr, fields = buf[pos + 4:pos + 4 + hlen], {}
        while hdr:
            flen = int.from_bytes(hdr[:4], "little")
            key, _, value = hdr[4:4 + flen].partition(b"=")
            fields[key.decode()] = value
            hdr = hdr[4 + flen:]
        pos += 4 + hlen
        dlen = int.from_bytes(buf[pos:pos + 4], "little")
        yield fields, buf[pos + 4:pos + 4 + dlen]
        pos += 4 + dlen


def scan_bag(path: Path) -> dict:
    """Minimal linear bag parser (independent of rosbags): chunk compressions
    and message record times in storage order."""
    import bz2

    import lz4.frame

    raw = path.read_bytes()
    assert raw.startswith(b"#ROSBAG V2.0\n")
    compressions, order = [], []
    for fields, data in bag_records(raw[13:]):
        if fields.get("op") == b"\x05":  # chunk
            comp = fields["compression"].decode()
            compressions.append(comp)
            inner = {"none": bytes, "bz2": bz2.decompress, "lz4": lz4.frame.decompress}[comp](data)
            for f, _ in bag_records(inner):
                if f.get("op") == b"\x02":  # message data
                    t = f["time"]
                    order.append(int.from_bytes(t[:4], "little") * 10**9 + int.from_bytes(t[4:], "little"))
    return {"chunks": len(compressions), "compression": sorted(set(compressions)),
            "linear_count": len(order), "file_order_sorted": order == sorted(order)}


def read_bag(path: Path):
    with AnyReader([path]) as reader:
        types = {c.topic: denormalize_msgtype(c.msgtype) for c in reader.connections}
        msgs = [(c.topic, ts, reader.deserialize(raw, c.msgtype)) for c, ts, raw in reader.messages()]
    return types, msgs, scan_bag(path)


# --------------------------------------------------------------------------
# Extractors: decoded message (mcap_ros2 / genpy / rosbags object) -> expect
# --------------------------------------------------------------------------

def ns(t) -> int:
    """Stamp as ns; genpy Time has secs/nsecs, the others sec/nanosec."""
    if hasattr(t, "secs"):
        return t.secs * 10**9 + t.nsecs
    return t.sec * 10**9 + t.nanosec


def v3(v) -> list[float]:
    return [v.x, v.y, v.z]


def q4(q) -> list[float]:
    return [q.x, q.y, q.z, q.w]


def raw_bytes(data) -> bytes:
    return data.tobytes() if isinstance(data, np.ndarray) else bytes(data)


def num(v: float):
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return float(v)


def decode_cloud(m) -> dict:
    """Reference PointCloud2 decoder: strided numpy views, one per field."""
    data = raw_bytes(m.data)
    if len(data) != m.row_step * m.height:
        return {"kind": "error", "contains": "PointCloud2",
                "detail": f"data {len(data)} != row_step*height {m.row_step * m.height}"}
    order = ">" if m.is_bigendian else "<"
    n = m.width * m.height
    cols = {}
    for f in m.fields:
        dt = np.dtype(POINTFIELD_DTYPE[f.datatype]).newbyteorder(order)
        if n == 0:
            cols[f.name] = np.zeros(0, dt)
            continue
        arr = np.ndarray((m.height, m.width), dt, buffer=data, offset=f.offset,
                         strides=(m.row_step, m.point_step))
        cols[f.name] = arr.reshape(-1).astype(dt.newbyteorder("="))
    x, y, z = (cols[k].astype(np.float64) for k in "xyz")
    keep = [i for i in range(n) if math.isfinite(x[i]) and math.isfinite(y[i]) and math.isfinite(z[i])]
    if "t" in cols:
        time_s = [int(cols["t"][i]) / 1e9 for i in keep]
    elif "time" in cols or "timestamp" in cols:
        tv = cols["time"] if "time" in cols else cols["timestamp"]
        time_s = [float(tv[i]) for i in keep]
    else:
        time_s = None
    return {
        "kind": "pointcloud", "stamp_ns": ns(m.header.stamp), "frame_id": m.header.frame_id,
        "width": m.width, "height": m.height,
        "points": [[float(x[i]), float(y[i]), float(z[i])] for i in keep],
        "intensity": [float(cols["intensity"][i]) for i in keep] if "intensity" in cols else None,
        "time_s": time_s,
        "ring": [int(cols["ring"][i]) for i in keep] if "ring" in cols else None,
    }


def pose_parts(p) -> dict:
    return {"stamp_ns": ns(p.header.stamp), "frame_id": p.header.frame_id,
            "position": v3(p.pose.position), "orientation": q4(p.pose.orientation)}


def extract(kind: str, m) -> dict:
    """Recompute a manifest expectation of ``kind`` from a decoded message."""
    h = getattr(m, "header", None)
    base = {"kind": kind}
    if h is not None and kind not in ("tf", "unknown"):
        base |= {"stamp_ns": ns(h.stamp), "frame_id": h.frame_id}
    if kind in ("pointcloud", "error"):
        return decode_cloud(m)
    if kind == "imu":
        return base | {"orientation": q4(m.orientation), "angular_velocity": v3(m.angular_velocity),
                       "linear_acceleration": v3(m.linear_acceleration)}
    if kind == "laser_scan":
        return base | {"angle_min": m.angle_min, "angle_max": m.angle_max, "angle_increment": m.angle_increment,
                       "range_min": m.range_min, "range_max": m.range_max,
                       "ranges": [num(float(r)) for r in m.ranges],
                       "intensities": [float(r) for r in m.intensities]}
    if kind == "odometry":
        return base | {"child_frame_id": m.child_frame_id, "position": v3(m.pose.pose.position),
                       "orientation": q4(m.pose.pose.orientation), "linear": v3(m.twist.twist.linear),
                       "angular": v3(m.twist.twist.angular)}
    if kind == "pose":
        return {"kind": kind, **pose_parts(m)}
    if kind == "path":
        return base | {"poses": [pose_parts(p) for p in m.poses]}
    if kind == "tf":
        return {"kind": kind, "transforms": [
            {"stamp_ns": ns(t.header.stamp), "parent": t.header.frame_id, "child": t.child_frame_id,
             "translation": v3(t.transform.translation), "rotation": q4(t.transform.rotation)}
            for t in m.transforms]}
    if kind == "image":
        d = raw_bytes(m.data)
        return base | {"width": m.width, "height": m.height, "encoding": m.encoding, "step": m.step,
                       "is_bigendian": bool(m.is_bigendian), "data_len": len(d), "data_sum": sum(d)}
    if kind == "compressed_image":
        d = raw_bytes(m.data)
        return base | {"format": m.format, "data_len": len(d), "data_sum": sum(d)}
    if kind == "occupancy_grid":
        i = m.info
        return base | {"resolution": i.resolution, "width": i.width, "height": i.height,
                       "origin_position": v3(i.origin.position), "origin_orientation": q4(i.origin.orientation),
                       "data": [int(x) for x in m.data]}
    if kind == "unknown":
        # The peer decoder knows the made-up schema (it is in the file); a
        # reader without it must report "not decodable".
        assert m.label.startswith("w")
        return {"kind": kind}
    raise ValueError(f"unknown expectation kind {kind!r}")


def same(a: Any, b: Any) -> bool:
    """Exact structural equality (ints and floats compare by value)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b or (isinstance(a, bool) and isinstance(b, bool) and a == b)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return float(a) == float(b)
    return a == b


# --------------------------------------------------------------------------

def check_file(outdir: Path, entry: dict) -> None:
    name = entry["file"]
    path = outdir / name
    if entry["format"] == "mcap":
        types, msgs, info = read_mcap(path)
    else:
        types, msgs, info = read_bag(path)
    msgs.sort(key=lambda x: x[1])  # stable: the readers already yield log-time order

    def expect_eq(what, have, want):
        if have != want:
            problem(f"{name}: {what}: file has {have!r}, manifest says {want!r}")

    expect_eq("message_count", len(msgs), entry["message_count"])
    if info.get("stats_count") is not None:
        expect_eq("statistics message_count", info["stats_count"], entry["message_count"])
    if "linear_count" in info:
        expect_eq("linear-scan message count", info["linear_count"], entry["message_count"])
    if "OUT of log-time order" in entry["layout"] and info.get("file_order_sorted", False):
        problem(f"{name}: layout says out of order, but messages are stored sorted")
    expect_eq("start_ns", min(m[1] for m in msgs), entry["start_ns"])
    expect_eq("end_ns", max(m[1] for m in msgs), entry["end_ns"])
    have_topics = {t: {"type": types[t], "count": sum(1 for m in msgs if m[0] == t)} for t in types}
    for t in sorted(set(have_topics) | set(entry["topics"])):
        expect_eq(f"topic {t}", have_topics.get(t), entry["topics"].get(t))

    by_topic: dict[str, list] = {}
    for topic, log_ns, dec in msgs:
        by_topic.setdefault(topic, []).append((log_ns, dec))
    first_seen = set()
    for exp in entry["messages"]:
        topic, idx = exp["topic"], exp["index"]
        lst = by_topic.get(topic, [])
        if idx >= len(lst):
            problem(f"{name}: {topic}[{idx}] missing")
            continue
        log_ns, dec = lst[idx]
        expect_eq(f"{topic}[{idx}] log_time_ns", log_ns, exp["log_time_ns"])
        want = exp["expect"]
        have = extract(want["kind"], dec)
        if want["kind"] == "error":
            if have["kind"] != "error":
                problem(f"{name}: {topic}[{idx}] expected a broken cloud, decodes fine")
        elif not same(want, have):
            diff = [k for k in want if not same(want.get(k), have.get(k))]
            problem(f"{name}: {topic}[{idx}] decoded value differs in {diff}")
        if idx == 0:
            first_seen.add(topic)
    missing = set(entry["topics"]) - first_seen
    if missing:
        problem(f"{name}: no expectation for the first message of {sorted(missing)}")
    status = "FAIL" if any(p.startswith(f"{name}:") for p in PROBLEMS) else "ok  "
    print(f"{status} {name:32s} {len(msgs):3d} msgs, {len(types):2d} topics, {info.get('chunks')} chunks "
          f"{info.get('compression')}, {len(entry['messages'])} expectations checked")


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    outdir = Path(argv[1])
    manifest = json.loads((outdir / "manifest.json").read_text())
    for entry in manifest["files"]:
        try:
            check_file(outdir, entry)
        except Exception as exc:  # a reader crash is a mismatch too
            problem(f"{entry['file']}: {type(exc).__name__}: {exc}")
    for p in sorted(outdir.iterdir()):
        if p.stat().st_size > 2 * 1024 * 1024 and p.name != "manifest.json":
            problem(f"{p.name} is larger than 2 MiB")
    if PROBLEMS:
        print(f"{len(PROBLEMS)} problem(s)")
        return 1
    print(f"all {len(manifest['files'])} fixtures match the manifest")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
