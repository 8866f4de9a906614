"""Trains the BEV scaffold detector shipped as `sitescan-bev-yolov8n-320.onnx`.

Not part of the tests (it needs PyTorch and ultralytics, gigabytes, and half an hour of two
CPU cores). What was run, on a 2-core Intel Xeon without a GPU:

    sitescan sim dataset --sites 200..500 --out ds320 --size 320
    python -m venv venv && venv/bin/pip install torch torchvision ultralytics onnx
    venv/bin/python assets/models/train_bev_yolo.py ds320/data.yaml 60 runs

From scratch (no pretrained weights: none can be fetched here), YOLOv8n, 320 x 320, 60 epochs,
batch 16. The augmentations keep what a BEV means: flips (the map has no preferred side),
mosaic and the default scale and translate; no hue, saturation or value jitter, since the
channels are height, density and intensity, not colours. Sites 200-499 only, so that sites
0-199, where the geometric detector is measured, stay unseen.

The export writes the DFL softmax out as max / subtract / exp / sum / divide (the same weights;
onnxruntime gives the original graph's outputs to 2.4e-7 relative on the validation images),
which tract runs in well under half the time of its Softmax (BENCHMARKS.md, "YOLO inference").
"""
import os
import sys
import time

os.environ.setdefault("YOLO_OFFLINE", "1")
import torch  # noqa: E402
from ultralytics import YOLO, settings  # noqa: E402
from ultralytics.nn.modules.block import DFL  # noqa: E402


def dfl_explicit_softmax(self, x):
    """DFL.forward with its softmax written out (what tests/peers/export_yolo.py does)."""
    b, _, a = x.shape
    x = x.view(b, 4, self.c1, a)
    e = (x - x.max(2, keepdim=True)[0]).exp()
    p = e / e.sum(2, keepdim=True)
    bins = torch.arange(self.c1, dtype=x.dtype).view(1, 1, self.c1, 1)
    return (p * bins).sum(2)


data, epochs, runs = sys.argv[1], int(sys.argv[2]), sys.argv[3]
settings.update({"sync": False, "runs_dir": os.path.abspath(runs)})
model = YOLO("yolov8n.yaml")
started = time.time()
model.train(data=data, imgsz=320, epochs=epochs, batch=16, workers=2, device="cpu",
            pretrained=False, amp=False, plots=False, name="bev", exist_ok=True,
            mosaic=1.0, fliplr=0.5, flipud=0.5, degrees=0.0, hsv_h=0.0, hsv_s=0.0, hsv_v=0.0,
            verbose=False)
print("train seconds", round(time.time() - started), flush=True)
metrics = model.val(data=data, imgsz=320, device="cpu", plots=False)
print("val mAP50", metrics.box.map50, "mAP50-95", metrics.box.map,
      "P", metrics.box.mp, "R", metrics.box.mr, flush=True)
DFL.forward = dfl_explicit_softmax
print("onnx", model.export(format="onnx", imgsz=320, opset=12, simplify=False, dynamic=False))
