#!/usr/bin/env python3
"""Python peer of the decode_pointcloud2 bench: the `mcap-ros2-support` reader on the same files.

Reads every sensor_msgs/msg/PointCloud2 with mcap.reader.make_reader + mcap_ros2's
DecoderFactory (iter_decoded_messages, log-time order), views each cloud's `data` as a NumPy
structured array (np.frombuffer with the dtype of the cloud's fields, no copy) and counts the
points with finite x, y and z, as sitescan does when it decodes an is_dense=false cloud.

    python benches/decode_pointcloud2_peer.py [--reps 3] [--json OUT] FILE...

Prints one line per file; with --json writes the medians for the driver script.
"""

import argparse
import json
import statistics
import sys
import time

import mcap
import mcap_ros2
import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

# sensor_msgs/PointField datatypes -> NumPy base types.
DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def cloud_dtype(msg):
    order = ">" if msg.is_bigendian else "<"
    return np.dtype(
        {
            "names": [f.name for f in msg.fields],
            "formats": [
                (order + DATATYPES[f.datatype], (f.count,)) if f.count > 1 else order + DATATYPES[f.datatype]
                for f in msg.fields
            ],
            "offsets": [f.offset for f in msg.fields],
            "itemsize": msg.point_step,
        }
    )


def decode_file(path):
    clouds = points = 0
    dtypes = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, _channel, _message, msg in reader.iter_decoded_messages(log_time_order=True):
            if schema is None or schema.name != "sensor_msgs/msg/PointCloud2":
                continue
            key = (tuple((x.name, x.offset, x.datatype, x.count) for x in msg.fields), msg.point_step, msg.is_bigendian)
            dtype = dtypes.get(key)
            if dtype is None:
                dtype = dtypes[key] = cloud_dtype(msg)
            n = msg.width * msg.height
            if msg.row_step == msg.width * msg.point_step:
                arr = np.frombuffer(msg.data, dtype=dtype, count=n)
            else:  # row padding: one strided view per row
                arr = np.concatenate(
                    [
                        np.frombuffer(msg.data, dtype=dtype, count=msg.width, offset=r * msg.row_step)
                        for r in range(msg.height)
                    ]
                )
            valid = np.isfinite(arr["x"]) & np.isfinite(arr["y"]) & np.isfinite(arr["z"])
            clouds += 1
            points += int(np.count_nonzero(valid))
    return clouds, points


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--json")
    args = ap.parse_args()
    results = []
    for path in args.files:
        secs = []
        for _ in range(args.reps):
            t = time.perf_counter()
            clouds, points = decode_file(path)
            secs.append(time.perf_counter() - t)
        s = statistics.median(secs)
        print(f"  python {path}: {clouds} clouds, {points} points, {points / s / 1e6:.1f} Mpoints/s, median {s:.3f} s", file=sys.stderr)
        results.append({"file": path, "clouds": clouds, "points": points, "python_s": s, "python_all_s": secs})
    if args.json:
        versions = {
            "python": sys.version.split()[0],
            "mcap": getattr(mcap, "__version__", "?"),
            "mcap_ros2": getattr(mcap_ros2, "__version__", "?"),
            "numpy": np.__version__,
        }
        with open(args.json, "w") as f:
            json.dump({"versions": versions, "results": results}, f, indent=2)


if __name__ == "__main__":
    main()
