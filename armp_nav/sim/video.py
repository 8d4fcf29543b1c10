"""Episode videos: side-by-side panels, an MP4 a browser plays, PNG sequences and a contact sheet.

The MP4 is H.264 (``libx264``, ``yuv420p``, the ``moov`` index at the front for
streaming: ``-movflags +faststart``), written by the ffmpeg binary that the
``imageio-ffmpeg`` wheel ships.  Frames are RGB ``(h, w, 3)`` uint8 arrays; opencv
(PNGs, resizing, captions) works in BGR, converted here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from armp_nav.errors import ArmpNavError, InvalidConfigError

#: libx264 constant rate factor of the episode videos (0 lossless .. 51 worst; 23 is x264's default)
VIDEO_CRF = 20


class VideoFrameError(ArmpNavError, ValueError):
    """A frame given to :class:`FrameWriter` is not an ``(h, w, 3)`` RGB image."""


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


def ffmpeg_exe() -> str:
    """The ffmpeg binary inside the ``imageio-ffmpeg`` wheel."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise ImportError("writing videos needs imageio-ffmpeg: pip install imageio-ffmpeg") from exc
    return imageio_ffmpeg.get_ffmpeg_exe()


def _h264_writer(path: Path, size: tuple[int, int], fps: float):
    """A started ``imageio_ffmpeg.write_frames`` generator: send it RGB24 frames of ``size``
    (w, h), both even; close it to finish the file."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.write_frames(
        str(path), size, fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
        quality=None, macro_block_size=2, ffmpeg_log_level="error",
        output_params=["-crf", str(VIDEO_CRF), "-preset", "medium", "-movflags", "+faststart"],
    )
    gen.send(None)  # starts ffmpeg
    return gen


class FrameWriter:
    """Collects an episode's frames; writes an H.264 MP4 (``<name>.mp4``), optionally
    ``frames/frame_00000.png``..., and a contact sheet into ``out_dir``.

    fps : video frame rate: frames per second of simulated time, so the video plays in
        real time when each frame is ``1 / fps`` simulated seconds after the last.
    png : also keep every frame as a PNG.
    """

    def __init__(self, out_dir: str | Path, fps: float = 30.0, png: bool = True, name: str = "episode") -> None:
        self.out = Path(out_dir)
        self.fps = float(fps)
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise InvalidConfigError(f"FrameWriter fps must be a positive number, got {fps!r}")
        self.png = png
        self.name = name
        self.frames: list[np.ndarray] = []
        self._video = None
        self._size: tuple[int, int] | None = None

    @property
    def path(self) -> Path:
        """The MP4's path."""
        return self.out / f"{self.name}.mp4"

    def add(self, frame: np.ndarray) -> None:
        cv2 = _cv2()
        f = np.ascontiguousarray(frame, dtype=np.uint8)
        if f.ndim != 3 or f.shape[2] != 3 or f.shape[0] < 2 or f.shape[1] < 2:
            raise VideoFrameError(f"a frame must be an (h, w, 3) RGB array of at least 2 x 2 pixels, got shape {f.shape}")
        if self._size is None:
            self._size = (f.shape[1] // 2 * 2, f.shape[0] // 2 * 2)  # yuv420p wants even sizes
            self.out.mkdir(parents=True, exist_ok=True)
            ffmpeg_exe()
            self._video = _h264_writer(self.path, self._size, self.fps)
        if (f.shape[1], f.shape[0]) != self._size:
            f = np.ascontiguousarray(cv2.resize(f, self._size, interpolation=cv2.INTER_AREA))
        self._video.send(f)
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
        self._video.close()
        self._video = None
        return self.path


__all__ = ["FrameWriter", "VideoFrameError", "VIDEO_CRF", "ffmpeg_exe", "side_by_side", "fit_height", "caption"]
