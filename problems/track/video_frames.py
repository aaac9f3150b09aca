"""Video frames for the image likelihood: a video file read on demand (the last few frames
kept) or a list of arrays, with the C libraries' messages kept off stderr (bad input must be
one line)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections import OrderedDict
from typing import Iterator, Sequence

import cv2
import numpy as np


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence the C libraries' messages on file descriptor 2 (FFmpeg prints e.g. "moov
    atom not found" for a broken file): bad input must be one line on stderr."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


class VideoFrames:
    """Frames of a video file (read on demand, the last few kept) or of a list of arrays."""

    def __init__(self, source: str | os.PathLike[str] | Sequence[np.ndarray], keep: int = 8):
        self._keep = keep
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        if isinstance(source, (str, os.PathLike)):
            self.path = os.fspath(source)
            if not os.path.isfile(self.path):
                raise ValueError(f"{self.path}: cannot read video (no such file)")
            with _quiet_stderr():
                cap = cv2.VideoCapture(self.path)
                ok, first = cap.read() if cap.isOpened() else (False, None)
            if not ok:
                cap.release()
                raise ValueError(f"{self.path}: cannot read video (no frame could be decoded)")
            self.fps = float(cap.get(cv2.CAP_PROP_FPS)) or float("nan")
            count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            self._cap, self._next = cap, 1
            self._cache[0] = first
            self.n_frames = count if count > 0 else 1
            self._frames = None
        else:
            self.path, self.fps, self._cap = None, float("nan"), None
            self._frames = list(source)
            if not self._frames:
                raise ValueError("no frames")
            self.n_frames = len(self._frames)
            first = self._frames[0]
        self.image_size = (first.shape[1], first.shape[0])

    def __len__(self) -> int:
        return self.n_frames

    def __getitem__(self, k: int) -> np.ndarray:
        if not 0 <= k < self.n_frames:
            raise IndexError(f"frame {k} outside 0..{self.n_frames - 1}")
        if self._frames is not None:
            return self._frames[k]
        if k in self._cache:
            return self._cache[k]
        with _quiet_stderr():
            if k != self._next:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, k)
            ok, frame = self._cap.read()
        if not ok:
            raise ValueError(f"{self.path}: cannot decode frame {k}")
        self._next = k + 1
        self._cache[k] = frame
        while len(self._cache) > self._keep:
            self._cache.popitem(last=False)
        return frame

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
