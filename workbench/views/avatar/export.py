"""The Avatar view's background work: the utterance (synthesised from the project's codebook,
or a recorded original's tracked frames) and the mp4 export along a pose path. Plain
``fn(progress, cancel)`` functions for :class:`workbench.jobs.Job`."""
from __future__ import annotations

from pathlib import Path

__all__ = ["resolve_yaw_path", "utterance_work", "export_work"]


def resolve_yaw_path(spec: str, duration: float) -> str:
    """``END`` in a yaw path -> the utterance's duration in seconds
    (:func:`core.avatar.animation.resolve_end`)."""
    from core.avatar.animation import resolve_end

    return resolve_end(spec, duration)


def utterance_work(directory: Path, request: dict, workdir: Path, model=None):
    """``{"text"}`` / ``{"sentence"}``: synthesis (:func:`core.avatar.avatar_utterance`);
    ``{"media"}``: that media's tracked frames on ``model``
    (:func:`core.avatar.tracked_utterance`)."""
    def run(progress, cancel):
        if "media" in request:
            from core.avatar.video import tracked_utterance

            return tracked_utterance(directory, request["media"], model=model,
                                     workdir=workdir, progress=progress, cancel=cancel)
        from core.avatar.video import avatar_utterance

        return avatar_utterance(directory, workdir=workdir, progress=progress, cancel=cancel,
                                **request)
    return run


def export_work(path: Path, utt, model, poses, size, options: dict):
    """Render ``utt`` along ``poses`` to ``path`` (mp4 with the utterance's audio) with an
    avatar of its own (an OpenGL context of the worker thread)."""
    def run(progress, cancel):
        from core.avatar import Avatar, render_avatar_video

        av = Avatar(model, size=size, kind=options["camera"])
        try:
            render_avatar_video(av, utt.params, utt.fps, path, poses=poses, audio=utt.audio,
                                progress=progress, cancel=cancel, textured=options["textured"],
                                wireframe=options["wireframe"], lighting=options["lighting"],
                                points=av.mesh.constrained if options["points"] else None)
        finally:
            av.release()
        return str(path)
    return run
