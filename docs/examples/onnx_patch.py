"""P(traversable) of a robot pose on an elevation grid, from a quadtrav ONNX export, with
numpy and onnxruntime only.  python onnx_patch.py MODEL.onnx HEIGHTS.npy RESOLUTION X Y YAW
HEIGHTS.npy: metres, row k at y = k * RESOLUTION, column l at x = l * RESOLUTION."""
import json
import sys

import numpy as np
import onnxruntime


def bilinear(h, fx, fy):  # h[row, col] at (fx, fy) in cells, clamped to the grid
    fx, fy = np.clip(fx, 0, h.shape[1] - 1), np.clip(fy, 0, h.shape[0] - 1)
    ix = np.minimum(fx.astype(int), h.shape[1] - 2)
    iy = np.minimum(fy.astype(int), h.shape[0] - 2)
    tx, ty = fx - ix, fy - iy
    return ((1 - ty) * ((1 - tx) * h[iy, ix] + tx * h[iy, ix + 1])
            + ty * ((1 - tx) * h[iy + 1, ix] + tx * h[iy + 1, ix + 1]))


def patch(h, res, x, y, yaw, meta):  # the export's 'layout' and 'heading' entries
    p, side = int(meta["patch_size"]), float(meta["patch_side_m"])
    ahead = float(meta["patch_ahead_m"])
    c = (np.arange(p) + 0.5) * side / p - side / 2
    v, u = np.meshgrid(c, c + ahead, indexing="ij")  # i across (right to left), j along
    wx, wy = x + np.cos(yaw) * u - np.sin(yaw) * v, y + np.sin(yaw) * u + np.cos(yaw) * v
    return bilinear(h, wx / res, wy / res) - bilinear(h, np.array(x / res), np.array(y / res))


model, grid, res, x, y, yaw = sys.argv[1], np.load(sys.argv[2]), *map(float, sys.argv[3:7])
session = onnxruntime.InferenceSession(model, providers=["CPUExecutionProvider"])
meta = {key.removeprefix("quadtrav."): value
        for key, value in session.get_modelmeta().custom_metadata_map.items()}
assert meta["heights"].startswith("base"), "this example cuts 'base' patches only"
heights = patch(grid, res, x, y, yaw, meta)[None].astype(np.float32)  # a batch of one
p = session.run(["p_traversable"], {"heights": heights})[0][0]
if meta["calibration"] != "none":  # the calibrate stage's map, when the export has one
    table = json.loads(meta["calibration"])
    p = np.interp(p, table["scores"], table["probabilities"])
print(f"P(traversable) = {float(p):.6f}")
