"""Builds the small YOLO test models of tests/data/yolo/ (a by-hand step; the tests do not run it).

  python3 -m venv /tmp/yolo-venv
  /tmp/yolo-venv/bin/pip install torch ultralytics onnx onnxruntime   # ~2 min, no model download
  /tmp/yolo-venv/bin/python tests/peers/export_yolo.py tests/data/yolo

Writes, each a static-shape [1, 3, 320, 320] ONNX graph (opset 17, no NMS inside):

  yolov5n-320.onnx       YOLOv5n (backbone and neck from ultralytics' yolov5n.yaml) with YOLOv5's
                         anchor head, nc = 1: output [1, 6300, 6] (cx, cy, w, h, obj, cls).
  yolov8n-320.onnx       YOLOv8n from yolov8n.yaml, nc = 2, exported as ultralytics does:
                         output [1, 6, 2100] (cx, cy, w, h, cls0, cls1).
  yolov8n-320-dfl.onnx   the same weights, its DFL softmax written out as max / subtract / exp /
                         sum / divide (tract runs the Softmax op of the original on a slow
                         strided path); same output, equal up to float rounding (checked here).

The weights are random (seeded), not trained: the models exist to check that tract and
onnxruntime compute the same thing. So that the outputs depend on the input, BatchNorm statistics
are recalibrated on BEV-like images (dark ground, bright thin rectangles), and the score biases
are shifted so that a few dozen boxes pass a 0.25 confidence. Conv + BatchNorm are fused before
export, as ultralytics' own export does.
"""

import math
import os
import sys

import numpy as np
import torch
import torch.nn as nn

from ultralytics.nn.modules.head import Detect
from ultralytics.nn.tasks import DetectionModel

SIZE = 320
OPSET = 17


def bev_like_images(n, seed):
    """BEV composites: mostly black ground, noisy speckle, and bright long thin rectangles
    (scaffolds: red = tall, green = dense) at random places and orientations (axis-aligned)."""
    rng = np.random.default_rng(seed)
    imgs = np.zeros((n, 3, SIZE, SIZE), dtype=np.float32)
    for k in range(n):
        img = imgs[k]
        img += (rng.random((3, SIZE, SIZE)) < 0.05) * rng.random((3, SIZE, SIZE)) * 0.4
        for _ in range(rng.integers(1, 6)):
            long_, thin = rng.integers(30, 160), rng.integers(4, 16)
            w, h = (long_, thin) if rng.random() < 0.5 else (thin, long_)
            x, y = rng.integers(0, SIZE - w), rng.integers(0, SIZE - h)
            img[0, y:y + h, x:x + w] = rng.uniform(0.3, 1.0)
            img[1, y:y + h, x:x + w] = rng.uniform(0.5, 1.0)
            img[2, y:y + h, x:x + w] = rng.uniform(0.1, 0.6)
        # Letterbox bars, as the detector pads a non-square BEV.
        bar = rng.integers(0, 60)
        img[:, :bar, :] = 114 / 255
    return torch.from_numpy(imgs)


class V5Detect(nn.Module):
    """YOLOv5's anchor head (models/yolo.py Detect, v6+): per level a 1x1 conv to
    na * (5 + nc), sigmoid, xy = (2 s - 0.5 + grid) * stride, wh = (2 s)^2 * anchor."""

    ANCHORS = [[10, 13, 16, 30, 33, 23], [30, 61, 62, 45, 59, 119], [116, 90, 156, 198, 373, 326]]

    def __init__(self, nc, ch, strides, f, i):
        super().__init__()
        self.nc, self.no, self.na, self.nl = nc, nc + 5, 3, len(ch)
        self.m = nn.ModuleList(nn.Conv2d(c, self.na * self.no, 1) for c in ch)
        self.register_buffer("strides", torch.tensor(strides, dtype=torch.float32))
        self.register_buffer("anchors", torch.tensor(self.ANCHORS, dtype=torch.float32).view(3, 3, 2))
        self.f, self.i, self.type = f, i, "V5Detect"
        for mi, s in zip(self.m, strides):  # YOLOv5's bias init (models/yolo.py _initialize_biases)
            b = mi.bias.view(self.na, -1)
            b.data[:, 4] += math.log(8 / (640 / s) ** 2)
            b.data[:, 5:] += math.log(0.6 / (nc - 0.99999))

    def forward(self, xs):
        if self.training:
            return [m(x) for m, x in zip(self.m, xs)]
        z = []
        for k, x in enumerate(xs):
            x = self.m[k](x)
            bs, _, ny, nx = x.shape
            x = x.view(bs, self.na, self.no, ny, nx).permute(0, 1, 3, 4, 2)
            y = x.sigmoid()
            yv, xv = torch.meshgrid(torch.arange(ny), torch.arange(nx), indexing="ij")
            grid = torch.stack((xv, yv), 2).view(1, 1, ny, nx, 2).float() - 0.5
            anchor_grid = self.anchors[k].view(1, self.na, 1, 1, 2)
            xy = (y[..., :2] * 2 + grid) * self.strides[k]
            wh = (y[..., 2:4] * 2) ** 2 * anchor_grid
            z.append(torch.cat((xy, wh, y[..., 4:]), -1).view(bs, -1, self.no))
        return torch.cat(z, 1)


def v5n(nc):
    model = DetectionModel("yolov5n.yaml", nc=nc, verbose=False)
    old = model.model[-1]
    ch = [seq[0].conv.in_channels for seq in old.cv2]
    head = V5Detect(nc, ch, [8, 16, 32], old.f, old.i)
    model.model[-1] = head
    model.stride = torch.tensor([8.0, 16.0, 32.0])
    return model


def recalibrate(model, images):
    """BatchNorm running statistics from `images` (cumulative average), then eval mode."""
    for m in model.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.reset_running_stats()
            m.momentum = None
    model.train()
    with torch.no_grad():
        for batch in images.split(8):
            model(batch)
    model.eval()


def logit(p):
    return math.log(p / (1 - p))


def shift_bias(convs, channels, scores, target_quantile, target_score):
    """Adds one constant to the bias of `channels` of `convs` so that the `target_quantile`
    quantile of `scores` (sigmoid outputs of those channels) becomes `target_score`."""
    s = np.clip(np.quantile(scores, target_quantile), 1e-6, 1 - 1e-6)
    delta = logit(target_score) - logit(float(s))
    with torch.no_grad():
        for conv in convs:
            conv.bias[channels(conv)] += delta


def export(model, path, sample):
    model.eval()
    torch.onnx.export(model, sample, path, opset_version=OPSET, input_names=["images"],
                      output_names=["output0"], dynamo=False)
    print(f"{path}: {os.path.getsize(path) / 1e6:.1f} MB")


def dfl_explicit_softmax(self, x):
    """DFL (ultralytics.nn.modules.block.DFL.forward) with its softmax written out."""
    b, _, a = x.shape
    x = x.view(b, 4, self.c1, a)
    e = (x - x.max(2, keepdim=True)[0]).exp()
    p = e / e.sum(2, keepdim=True)
    bins = torch.arange(self.c1, dtype=x.dtype).view(1, 1, self.c1, 1)
    return (p * bins).sum(2)


def main(out_dir):
    torch.manual_seed(0)
    os.makedirs(out_dir, exist_ok=True)
    calib = bev_like_images(64, seed=1)
    sample = bev_like_images(1, seed=2)

    # YOLOv5n, one class (scaffold).
    m5 = v5n(nc=1)
    recalibrate(m5, calib)
    m5 = m5.fuse(verbose=False) if hasattr(m5, "fuse") else m5
    with torch.no_grad():
        out = torch.cat([m5(b) for b in calib[:16].split(8)])
    head = m5.model[-1]
    # Objectness: the best 0.05 % of boxes above 0.5; class score around 0.9.
    shift_bias(head.m, lambda c: [a * head.no + 4 for a in range(head.na)],
               out[..., 4].numpy(), 0.9995, 0.5)
    shift_bias(head.m, lambda c: [a * head.no + 5 + k for a in range(head.na) for k in range(head.nc)],
               out[..., 5:].numpy(), 0.5, 0.9)
    export(m5, os.path.join(out_dir, "yolov5n-320.onnx"), sample)

    # YOLOv8n, two classes.
    m8 = DetectionModel("yolov8n.yaml", nc=2, verbose=False)
    recalibrate(m8, calib)
    m8 = m8.fuse(verbose=False)
    det = m8.model[-1]
    det.export, det.format = True, "onnx"
    with torch.no_grad():
        out = torch.cat([m8(b) for b in calib[:16].split(8)])
    # Class scores: the best 0.1 % of (box, class) pairs above 0.4.
    shift_bias([seq[-1] for seq in det.cv3], lambda c: list(range(c.out_channels)),
               out[:, 4:].numpy(), 0.999, 0.4)
    export(m8, os.path.join(out_dir, "yolov8n-320.onnx"), sample)
    from ultralytics.nn.modules.block import DFL
    original = DFL.forward
    DFL.forward = dfl_explicit_softmax
    export(m8, os.path.join(out_dir, "yolov8n-320-dfl.onnx"), sample)
    DFL.forward = original

    # The rewritten graph must compute what the original does.
    import onnxruntime as ort
    x = bev_like_images(4, seed=3).numpy()
    for name in ["yolov8n-320.onnx", "yolov8n-320-dfl.onnx"]:
        s = ort.InferenceSession(os.path.join(out_dir, name), providers=["CPUExecutionProvider"])
        outs = [s.run(None, {"images": x[k:k + 1]})[0] for k in range(4)]
        if name.endswith("dfl.onnx"):
            d = max(float(np.abs(a - b).max()) for a, b in zip(ref, outs))
            print(f"DFL rewrite vs original (onnxruntime): max abs diff {d:.2e}")
            assert d < 1e-3, d
        else:
            ref = outs
            n = [(o[0, 4:].max(0) > 0.25).sum() for o in outs]
            print(f"yolov8n boxes above 0.25 per image: {n}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/yolo")
