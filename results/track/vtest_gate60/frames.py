"""frames.py BASE_OVERLAY GATE_OVERLAY OUT.jpg: frames 0, 20, 30, 39, 46, 59 (crop u 220-520, v 150-350 px)
of two overlay videos, one row each (top: no gate, bottom: identity gate)."""
import sys

import cv2
import numpy as np


def frames(path):
    c, out = cv2.VideoCapture(path), []
    while (got := c.read())[0]:
        out.append(got[1])
    return out


rows = []
for name, path in (("AW, no gate (b16b740)", sys.argv[1]), ("AW, identity gate", sys.argv[2])):
    fr, tiles = frames(path), []
    for k in (0, 20, 30, 39, 46, 59):
        t = fr[k][150:350, 220:520].copy()
        cv2.putText(t, f"{name} frame {k}", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
        tiles.append(t)
    rows.append(np.concatenate(tiles, axis=1))
cv2.imwrite(sys.argv[3], np.concatenate(rows, axis=0), [cv2.IMWRITE_JPEG_QUALITY, 85])
