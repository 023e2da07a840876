"""Media in and out, the bottom stage: video files read frame-exactly and written with audio
(PyAV), atomic file writes, progress and cancellation for long jobs.

Takes files on disk; gives frames as ``(H, W, 3) uint8`` RGB arrays and audio as sample arrays.
Imports no other stage.
"""
from core.media.atomic import atomic_open, atomic_write_bytes, atomic_write_text
from core.media.progress import Cancelled, ProgressFn, CancelFn, Reporter, console_progress
from core.media.video import (VideoError, VideoInfo, probe, write_video, read_audio, write_wav,
                              VideoReader)

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text", "Cancelled", "ProgressFn",
           "CancelFn", "Reporter", "console_progress", "VideoError", "VideoInfo", "probe",
           "write_video", "read_audio", "write_wav", "VideoReader"]
