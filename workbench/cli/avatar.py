"""``workbench avatar``: the 2.5D avatar (paper Section 6) speaking an utterance along a head
pose path, as an mp4 with its audio; or the avatar's checks and pictures."""
from __future__ import annotations

import json
from pathlib import Path

from workbench.cli.common import CommandError, progress_bar


def _size(text: str) -> tuple[int, int]:
    try:
        parts = [int(v) for v in text.lower().split("x")]
    except ValueError:
        raise CommandError(f"--size {text!r}: give W or WxH in pixels") from None
    w, h = (parts * 2)[:2]
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise CommandError(f"--size {text!r}: between 16 and 4096 pixels a side")
    return h, w


def add_avatar(sub) -> None:
    """``workbench avatar``."""
    av = sub.add_parser("avatar", help="the 2.5D avatar: a generic 3D face mesh driven by the "
                        "synthesis (Eq. 6-7), turned along a pose path, as an mp4")
    av.add_argument("project", help="a project folder with codebook.npz and its model")
    src = av.add_mutually_exclusive_group(required=True)
    src.add_argument("--text", help="text to speak (Festival gives the phones and the audio)")
    src.add_argument("--phones", metavar="FILE", help="phones with durations (.lab, TextGrid, "
                     ".csv, .segs); --audio is its soundtrack")
    src.add_argument("--transcript", help="words of --audio (pocketsphinx forced alignment)")
    src.add_argument("--sentence", help="a held-out sentence of the codebook (its phones)")
    src.add_argument("--media", help="a recorded original instead: the media's tracked (else "
                     "annotated) frames projected on the project's latest model")
    av.add_argument("--audio", metavar="WAV")
    av.add_argument("--lts", action="store_true",
                    help="allow words outside CMUdict (Festival guesses them)")
    av.add_argument("-o", "--output", required=True, metavar="OUT.mp4|OUT.png",
                    help=".mp4: the utterance along the pose path, with audio; .png: one frame "
                         "(--frame) at each of --yaws side by side")
    av.add_argument("--frame", type=int, help="with .png: the frame (default the middle one)")
    av.add_argument("--yaws", default="-30,0,30",
                    help="with .png: yaws in degrees (write --yaws=-30,0,30)")
    av.add_argument("--first", type=int, help="with --media: first frame number")
    av.add_argument("--last", type=int, help="with --media: last frame number")
    av.add_argument("--yaw-path", default="", metavar="T:DEG,...",
                    help="head yaw key poses, seconds:degrees (e.g. '0:-30,END:30', END the "
                         "utterance's end; + turns the nose to the viewer's right); linear "
                         "between keys")
    av.add_argument("--pitch-path", default="", metavar="T:DEG,...", help="nose up +")
    av.add_argument("--roll-path", default="", metavar="T:DEG,...",
                    help="counter-clockwise on screen +")
    av.add_argument("--pose-track", metavar="CSV",
                    help="head poses per key instead of the paths: a CSV with 'time' (s) and any "
                         "of yaw, pitch, roll (degrees), tx, ty, tz (model pixels)")
    av.add_argument("--size", default="512", help="W or WxH pixels (default 512)")
    av.add_argument("--orthographic", action="store_true",
                    help="orthographic camera (default perspective)")
    av.add_argument("--fov", type=float, default=20.0, help="perspective field of view, degrees")
    av.add_argument("--lighting", type=float, default=0.0,
                    help="simple lighting, 0 (the texture as it is) to 1")
    av.add_argument("--wireframe", action="store_true", help="draw the mesh's edges")
    av.add_argument("--points", action="store_true", help="mark the constrained vertices")
    av.add_argument("--correspondence", metavar="FILE",
                    help="landmark -> vertex file (default the shipped one of the scheme)")
    av.add_argument("--length", type=float, default=64.0,
                    help="Eq. 7's fall-off length in reference pixels (default 64, Pighin)")
    av.add_argument("--n", type=int, default=3, help="N best examples blended (default 3)")
    av.add_argument("--json", action="store_true")
    av.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    av.set_defaults(func=cmd_avatar)


def cmd_avatar(args) -> int:
    from core.avatar import AvatarError, CorrespondenceError, MeshError, RendererError
    from core.media import VideoError
    from core.speech import AlignmentFailed, UnknownPhoneError, UnknownWordError
    from core.store import StoreError
    from core.synthesis import CodebookError, RenderError, SynthError

    if args.audio and args.text:
        raise CommandError("--audio goes with --transcript or --phones, not with --text")
    if args.transcript and not args.audio:
        raise CommandError("--transcript needs the --audio it transcribes")
    out = Path(args.output)
    if out.suffix.lower() not in (".mp4", ".png"):
        raise CommandError(f"{out}: the output is an .mp4 (a video) or a .png (stills)")
    try:
        yaws = tuple(float(v) for v in args.yaws.split(","))
    except ValueError:
        raise CommandError(f"--yaws {args.yaws!r}: degrees separated by commas") from None
    if (args.first is not None or args.last is not None) and not args.media:
        raise CommandError("--first and --last go with --media")
    from core.avatar.video import make_avatar_video

    try:
        summary = make_avatar_video(
            args.project, out, size=_size(args.size),
            kind="orthographic" if args.orthographic else "perspective", fov=args.fov,
            yaw=args.yaw_path, pitch=args.pitch_path, roll=args.roll_path,
            lighting=args.lighting, wireframe=args.wireframe, points=args.points,
            correspondence=args.correspondence, length=args.length, n_best=args.n,
            text=args.text, phones=args.phones, audio=args.audio, transcript=args.transcript,
            sentence=args.sentence, **({"lts": True} if args.lts else {}), yaws=yaws,
            frame=args.frame, pose_track=args.pose_track,
            **({"media": args.media, "first": args.first, "last": args.last}
               if args.media else {}), progress=progress_bar(args))
    except (AvatarError, CorrespondenceError, MeshError, RendererError, RenderError, SynthError,
            CodebookError, VideoError, UnknownWordError, UnknownPhoneError, AlignmentFailed,
            StoreError, ValueError) as exc:
        msg = str(exc)
        if "CMUdict" in msg:
            msg += " (on the command line: --lts)"
        raise CommandError(msg) from None
    if args.json:
        print(json.dumps(summary))
    else:
        what = (f"{summary['frames']} frames at {summary['fps']:g} fps"
                if out.suffix.lower() == ".mp4" else f"stills at yaw {args.yaws}")
        print(f"{summary['output']}: {what} ({summary['label']}), "
              f"{summary['size'][1]}x{summary['size'][0]}, {summary['camera']} camera"
              f"{', with audio' if summary['audio'] else ''} "
              f"({summary['ms']['per_frame']:.1f} ms per frame; {summary['renderer']})")
    return 0
