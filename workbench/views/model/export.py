"""The Model view's file output: a PNG of the face shown, and a GIF or mp4 of one mode sweeping
(:func:`sweep_values`), each written atomically. Plain functions without Qt.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

from core.media import atomic_write_bytes

__all__ = ["sweep_values", "write_png", "check_animation_path", "write_animation"]


def sweep_values(k_sd: float, n_frames: int) -> np.ndarray:
    """(n_frames,) values in sd over one period 0 -> +k -> 0 -> -k -> (0): a sine sweep."""
    return k_sd * np.sin(2 * np.pi * np.arange(n_frames) / n_frames)


def write_png(path, image: np.ndarray) -> Path:
    """``image`` (H, W, 3) uint8 to a PNG, atomically (temp file + os.replace)."""
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG")
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def check_animation_path(path) -> str:
    ext = Path(path).suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError(f"{Path(path).name}: choose a .gif or .mp4 file name")
    return ext


def write_animation(path, frames: list[np.ndarray], fps: float = 25.0) -> Path:
    """Frames (H, W, 3) uint8 to a looping GIF (PIL) or an H.264 mp4
    (``core.media.write_video``), chosen by the extension; written atomically either way."""
    if check_animation_path(path) == ".mp4":
        from core.media import write_video
        write_video(path, frames, fps)
    else:
        buf = io.BytesIO()
        ims = [Image.fromarray(f) for f in frames]
        ims[0].save(buf, format="GIF", save_all=True, append_images=ims[1:],
                    duration=int(round(1000 / fps)), loop=0)
        atomic_write_bytes(path, buf.getvalue())
    return Path(path)
