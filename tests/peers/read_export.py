"""Reads point clouds exported by sitescan with real readers (laspy for LAS, plyfile for PLY)
and prints what they decoded, as JSON, for tests/export_peers.rs to compare.

Usage: read_export.py FILE...   (.las or .ply, any number)
Output: {FILE: {"x": [...], "y": [...], "z": [...], "intensity": [...], ...header fields}}
"""

import json
import sys

import laspy
from plyfile import PlyData


def read_las(path):
    las = laspy.read(path)
    h = las.header
    return {
        "version": f"{h.version.major}.{h.version.minor}",
        "point_format": h.point_format.id,
        "point_count": int(h.point_count),
        "offset_to_point_data": int(h.offset_to_point_data),
        "scales": [float(v) for v in h.scales],
        "offsets": [float(v) for v in h.offsets],
        "mins": [float(v) for v in h.mins],
        "maxs": [float(v) for v in h.maxs],
        "x": [float(v) for v in las.x],
        "y": [float(v) for v in las.y],
        "z": [float(v) for v in las.z],
        "intensity": [int(v) for v in las.intensity],
        "return_number": sorted({int(v) for v in las.return_number}),
        "number_of_returns": sorted({int(v) for v in las.number_of_returns}),
    }


def read_ply(path):
    ply = PlyData.read(path)
    v = ply["vertex"]
    return {
        "format": ply.header.split("\n")[1],
        "properties": [p.name for p in v.properties],
        "comments": list(ply.comments),
        "x": [float(a) for a in v["x"]],
        "y": [float(a) for a in v["y"]],
        "z": [float(a) for a in v["z"]],
        "intensity": [float(a) for a in v["intensity"]],
    }


def main():
    out = {}
    for path in sys.argv[1:]:
        out[path] = read_las(path) if path.endswith(".las") else read_ply(path)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
