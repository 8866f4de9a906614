"""Reads an MCAP written by sitescan with the real peers (PyPI mcap + mcap-ros2-support) and
prints what they decoded, as JSON, for tests/writer_roundtrip.rs to compare.

Usage: read_sitescan.py FILE.mcap
Output: {"profile": ..., "library": ..., "topics": {topic: {"type", "schema_encoding",
"message_encoding", "count", "first": <summary of the first decoded message>}}}
"""

import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def summarize(schema_name, msg):
    """The fields the Rust test checks, by type."""
    if schema_name.endswith("PointCloud2"):
        return {
            "frame_id": msg.header.frame_id,
            "stamp_ns": msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
            "width": msg.width,
            "height": msg.height,
            "point_step": msg.point_step,
            "fields": [[f.name, f.offset, f.datatype] for f in msg.fields],
            "data_len": len(msg.data),
        }
    if schema_name.endswith("Imu"):
        return {"angular_velocity": [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z],
                "orientation_covariance0": msg.orientation_covariance[0]}
    if schema_name.endswith("LaserScan"):
        ranges = [float(r) if math.isfinite(r) else str(float(r)) for r in msg.ranges]
        return {"ranges": ranges, "angle_min": msg.angle_min}
    if schema_name.endswith("Odometry"):
        p = msg.pose.pose.position
        return {"child_frame_id": msg.child_frame_id, "position": [p.x, p.y, p.z], "linear_x": msg.twist.twist.linear.x}
    if schema_name.endswith("Path"):
        return {"poses": len(msg.poses)}
    if schema_name.endswith("OccupancyGrid"):
        return {"width": msg.info.width, "height": msg.info.height, "data": list(msg.data)}
    if schema_name.endswith("PoseStamped"):
        q = msg.pose.orientation
        return {"orientation": [q.x, q.y, q.z, q.w]}
    if schema_name.endswith("TFMessage"):
        return {"children": [t.child_frame_id for t in msg.transforms]}
    if schema_name.endswith("CompressedImage"):
        return {"format": msg.format, "data_len": len(msg.data)}
    if schema_name.endswith("Image"):
        return {"encoding": msg.encoding, "data_len": len(msg.data), "step": msg.step}
    return {}


def main():
    path = sys.argv[1]
    out = {"topics": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        out["profile"] = header.profile
        out["library"] = header.library
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            t = out["topics"].setdefault(channel.topic, {
                "type": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": channel.message_encoding,
                "count": 0,
                "first": summarize(schema.name, decoded),
            })
            t["count"] += 1
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
