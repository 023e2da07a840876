"""Media in and out, the bottom stage: video files read frame-exactly and written with audio
(PyAV), atomic file writes, progress and cancellation for long jobs.

Takes files on disk; gives frames as ``(H, W, 3) uint8`` RGB arrays and audio as sample arrays.
Imports no other stage.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "atomic": ["atomic_open", "atomic_write_bytes", "atomic_write_text"],
    "progress": ["Cancelled", "ProgressFn", "CancelFn", "Reporter", "console_progress"],
    "video": ["VideoError", "VideoInfo", "probe", "write_video", "read_audio", "write_wav",
              "VideoReader", "set_decode_threads"],
})
