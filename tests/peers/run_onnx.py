"""onnxruntime peer of sitescan's YOLO detector (core::detect::yolo).

  run_onnx.py infer MODEL INPUT.f32 OUT_DIR [--conf 0.25] [--iou IOU] [--also RAW.f32 ...]
      Runs MODEL on the letterboxed input (raw little-endian f32, [1, 3, H, W] as the model
      wants) with onnxruntime, once with every graph optimisation (ORT_ENABLE_ALL) and once with
      none (ORT_DISABLE_ALL), one thread each. Writes OUT_DIR/ort_all.f32 and ort_none.f32 (the
      first output, raw f32) and OUT_DIR/result.json: the output shape, onnxruntime's
      disagreement with itself across the two levels, and the boxes after ultralytics-style
      post-processing (see postprocess) of ort_all and of each --also tensor (e.g. tract's).
  run_onnx.py bench MODEL INPUT.f32 --threads N [--runs 30]
      Prints one JSON line: the median / min latency in ms of ORT_ENABLE_ALL with N threads.
"""

import argparse
import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort

MAX_WH = 7680  # ultralytics: class offset of boxes so one NMS call is per class
MAX_NMS = 30000
MAX_DET = 300


def session(model, level, threads):
    opts = ort.SessionOptions()
    opts.graph_optimization_level = level
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    return ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])


def read_input(sess, path):
    shape = sess.get_inputs()[0].shape
    data = np.fromfile(path, dtype="<f4")
    return data.reshape(shape)


def layout_of(shape):
    _, a, b = shape
    return ("v8", a - 4) if a < b else ("v5", b - 5)


def nms_numpy(boxes, scores, iou_thres):
    """Greedy NMS as torchvision.ops.nms: best first, drop boxes with IoU > iou_thres."""
    order = np.argsort(-scores, kind="stable")
    x1, y1, x2, y2 = boxes.T
    areas = (x2 - x1) * (y2 - y1)
    keep = []
    suppressed = np.zeros(len(boxes), dtype=bool)
    for i in order:
        if suppressed[i]:
            continue
        keep.append(i)
        w = np.clip(np.minimum(x2[i], x2) - np.maximum(x1[i], x1), 0, None)
        h = np.clip(np.minimum(y2[i], y2) - np.maximum(y1[i], y1), 0, None)
        inter = w * h
        with np.errstate(invalid="ignore", divide="ignore"):  # empty boxes: NaN, never > thr
            iou = inter / (areas[i] + areas - inter)
        suppressed |= iou > iou_thres
    return np.array(keep, dtype=np.int64)


def postprocess(out, conf_thres, iou_thres):
    """ultralytics' non_max_suppression (and YOLOv5's for the v5 layout), one image, no
    multi-label: filter by confidence, xywh -> xyxy, best class, top MAX_NMS by score,
    class-offset NMS, at most MAX_DET. Boxes in model-input pixels."""
    layout, nc = layout_of(out.shape)
    if layout == "v8":
        p = out[0].T  # [N, 4 + nc]
        scores = p[:, 4:]
        xc = scores.max(1) > conf_thres
    else:
        p = out[0]  # [N, 5 + nc]
        xc = p[:, 4] > conf_thres
        scores = p[:, 5:] * p[:, 4:5]
    p, scores = p[xc], scores[xc]
    xy, wh = p[:, :2], p[:, 2:4]
    box = np.concatenate([xy - wh / 2, xy + wh / 2], 1)
    j = scores.argmax(1)
    confs = scores[np.arange(len(j)), j]
    m = confs > conf_thres
    box, confs, j = box[m], confs[m], j[m]
    order = np.argsort(-confs, kind="stable")[:MAX_NMS]
    box, confs, j = box[order], confs[order], j[order]
    keep = nms_numpy(box + (j * MAX_WH)[:, None].astype(np.float32), confs, iou_thres)[:MAX_DET]
    return [
        {"box_px": [float(v) for v in box[k]], "score": float(confs[k]), "class": int(j[k])}
        for k in keep
    ]


def self_diff(a, b):
    d = np.abs(a.astype(np.float64) - b.astype(np.float64))
    rel = d / np.maximum(np.abs(b.astype(np.float64)), 1.0)
    return {"max_abs": float(d.max()), "max_rel": float(rel.max())}


def infer(args):
    s_all = session(args.model, ort.GraphOptimizationLevel.ORT_ENABLE_ALL, 1)
    s_none = session(args.model, ort.GraphOptimizationLevel.ORT_DISABLE_ALL, 1)
    x = read_input(s_all, args.input)
    name = s_all.get_inputs()[0].name
    out_all = s_all.run(None, {name: x})[0]
    out_none = s_none.run(None, {name: x})[0]
    os.makedirs(args.out_dir, exist_ok=True)
    out_all.astype("<f4").tofile(os.path.join(args.out_dir, "ort_all.f32"))
    out_none.astype("<f4").tofile(os.path.join(args.out_dir, "ort_none.f32"))
    layout, nc = layout_of(out_all.shape)
    iou = args.iou if args.iou is not None else (0.7 if layout == "v8" else 0.45)
    result = {
        "shape": list(out_all.shape),
        "layout": layout,
        "classes": nc,
        "ort_self_diff": self_diff(out_all, out_none),
        "boxes_ort_all": postprocess(out_all, args.conf, iou),
        "boxes_also": [
            postprocess(np.fromfile(p, dtype="<f4").reshape(out_all.shape), args.conf, iou)
            for p in args.also
        ],
    }
    with open(os.path.join(args.out_dir, "result.json"), "w") as f:
        json.dump(result, f)


def bench(args):
    s = session(args.model, ort.GraphOptimizationLevel.ORT_ENABLE_ALL, args.threads)
    x = read_input(s, args.input)
    name = s.get_inputs()[0].name
    for _ in range(3):
        s.run(None, {name: x})
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        s.run(None, {name: x})
        times.append((time.perf_counter() - t0) * 1e3)
    print(json.dumps({"threads": args.threads, "median_ms": float(np.median(times)),
                      "min_ms": float(np.min(times)), "runs": args.runs}))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("infer")
    a.add_argument("model")
    a.add_argument("input")
    a.add_argument("out_dir")
    a.add_argument("--conf", type=float, default=0.25)
    a.add_argument("--iou", type=float, default=None)
    a.add_argument("--also", nargs="*", default=[])
    b = sub.add_parser("bench")
    b.add_argument("model")
    b.add_argument("input")
    b.add_argument("--threads", type=int, default=1)
    b.add_argument("--runs", type=int, default=30)
    args = ap.parse_args()
    {"infer": infer, "bench": bench}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
