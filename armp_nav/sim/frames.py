"""Frame dumps: side-by-side panels, PNG sequences, MP4 (opencv) and a contact sheet.

Frames are RGB ``(h, w, 3)`` uint8 arrays; opencv writes BGR, converted here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np


def _cv2():
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise ImportError("frame dumps need opencv: pip install opencv-python-headless") from exc
    return cv2


def fit_height(img: np.ndarray, height: int) -> np.ndarray:
    """Resize ``img`` to ``height`` rows keeping its aspect (nearest for small images)."""
    cv2 = _cv2()
    h, w = img.shape[:2]
    if h == height:
        return img
    width = max(1, int(round(w * height / h)))
    interp = cv2.INTER_NEAREST if h < height / 2 else cv2.INTER_AREA
    return cv2.resize(img, (width, height), interpolation=interp)


def side_by_side(panels: Sequence[np.ndarray], height: int = 240, gap: int = 4) -> np.ndarray:
    """Panels scaled to ``height`` and joined left to right with a dark gap."""
    parts = []
    for k, p in enumerate(panels):
        if k:
            parts.append(np.full((height, gap, 3), 20, np.uint8))
        p = np.asarray(p)
        if p.ndim == 3 and p.shape[2] == 1:
            p = np.repeat(p, 3, axis=2)
        parts.append(fit_height(p.astype(np.uint8), height))
    return np.concatenate(parts, axis=1)


def caption(img: np.ndarray, text: str) -> np.ndarray:
    """A copy of ``img`` with a line of text at its bottom-left."""
    cv2 = _cv2()
    out = img.copy()
    h = out.shape[0]
    cv2.rectangle(out, (0, h - 20), (min(out.shape[1], 9 * len(text) + 10), h), (0, 0, 0), -1)
    cv2.putText(out, text, (5, h - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out


class FrameWriter:
    """Collects an episode's frames; writes ``frames/frame_00000.png``..., an MP4 and a
    contact sheet into ``out_dir``.

    png : also keep every frame as a PNG; fps : video frame rate.
    """

    def __init__(self, out_dir: str | Path, fps: float = 30.0, png: bool = True, name: str = "episode") -> None:
        self.out = Path(out_dir)
        self.fps = float(fps)
        self.png = png
        self.name = name
        self.frames: list[np.ndarray] = []
        self._video = None
        self._size: tuple[int, int] | None = None

    def add(self, frame: np.ndarray) -> None:
        cv2 = _cv2()
        f = np.ascontiguousarray(frame, dtype=np.uint8)
        if self._size is None:
            self._size = (f.shape[1] // 2 * 2, f.shape[0] // 2 * 2)  # mp4v wants even sizes
            self.out.mkdir(parents=True, exist_ok=True)
            path = self.out / f"{self.name}.mp4"
            self._video = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, self._size)
            if not self._video.isOpened():
                raise OSError(f"opencv could not open {str(path)!r} for writing an MP4")
        if (f.shape[1], f.shape[0]) != self._size:
            f = cv2.resize(f, self._size, interpolation=cv2.INTER_AREA)
        self._video.write(f[:, :, ::-1])
        if self.png:
            d = self.out / "frames"
            d.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(d / f"frame_{len(self.frames):05d}.png"), f[:, :, ::-1])
        self.frames.append(f)

    def contact_sheet(self, n: int = 12, columns: int = 3, width: int = 960) -> Path | None:
        """A PNG grid of ``n`` frames spread evenly over the episode."""
        if not self.frames:
            return None
        cv2 = _cv2()
        pick = np.unique(np.linspace(0, len(self.frames) - 1, min(n, len(self.frames))).round().astype(int))
        tiles = []
        for k in pick:
            f = self.frames[k]
            scale = width / columns / f.shape[1]
            t = cv2.resize(f, (int(f.shape[1] * scale), int(f.shape[0] * scale)), interpolation=cv2.INTER_AREA)
            tiles.append(caption(t, f"frame {k} / t = {k / self.fps:.1f} s"))
        th, tw = tiles[0].shape[:2]
        rows = int(np.ceil(len(tiles) / columns))
        sheet = np.full((rows * th, columns * tw, 3), 255, np.uint8)
        for k, t in enumerate(tiles):
            r, c = divmod(k, columns)
            sheet[r * th:(r + 1) * th, c * tw:c * tw + t.shape[1]] = t[:, : tw]
        path = self.out / f"{self.name}_contact_sheet.png"
        cv2.imwrite(str(path), sheet[:, :, ::-1])
        return path

    def close(self) -> Path | None:
        """Finish the MP4 -> its path (None when no frame was added)."""
        if self._video is None:
            return None
        self._video.release()
        self._video = None
        return self.out / f"{self.name}.mp4"


__all__ = ["FrameWriter", "side_by_side", "fit_height", "caption"]
