"""The commands that need Qt: ``workbench gui`` (the window) and ``workbench audio`` (is there
sound on the preview's clock?). Qt is imported only when one of them runs, so every other
command starts without it."""
from __future__ import annotations

import argparse
import json


def add_gui(sub) -> None:
    """``workbench gui``."""
    g = sub.add_parser("gui", help="open the workbench window")
    g.add_argument("project", nargs="?",
                   help="a project folder (or a sample folder, imported on first open); a "
                   "folder that does not exist becomes a new, empty project (it says so)")
    g.add_argument("--no-create", action="store_true",
                   help="refuse a project folder that does not exist instead of creating it")
    g.add_argument("--media", metavar="NAME", help="start on this media (default the first)")
    g.add_argument("--frame", type=int, help="start at this frame (0-based)")
    g.add_argument("--screenshot", metavar="DIR",
                   help="render each view offscreen to DIR/<view>.png and exit")
    g.set_defaults(func=cmd_gui)


def cmd_gui(args) -> int:
    from workbench.app import run_gui

    return run_gui(args.project, screenshot_dir=args.screenshot, frame=args.frame,
                   media=args.media, create=not args.no_create)


def add_audio(sub) -> None:
    """``workbench audio``."""
    a = sub.add_parser("audio", help="play a sound through the preview's "
                       "playback clock and report what happened")
    a.add_argument("wav", nargs="?", help="a wav file (default a 1 s 440 Hz tone)")
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=cmd_audio)


def cmd_audio(args) -> int:
    from workbench.audio_check import check_audio

    r = check_audio(args.wav)
    if args.json:
        print(json.dumps(r, indent=1))
    elif r["sound_played"]:
        print(f"sound played through {r['device_name']!r}: it started {r['start_latency_ms']} ms "
              f"after play; {r['frames_shown']} frames shown, at most "
              f"{r['video_ahead_of_audio_ms']:.0f} ms ahead of the sound")
    else:
        print(f"no sound: {r['note'] or r['device_note']}")
    return 0 if r["sound_played"] else 1


def add_live(sub) -> None:
    """``workbench live``."""
    a = sub.add_parser("live", help="the talker's face speaking live with the default sound "
                       "input (the acoustic predictor, workbench acoustic PROJECT)")
    a.add_argument("project", help="a project folder with codebook.npz and acoustic.npz")
    a.add_argument("--device", help="the input device's name (default: the default input)")
    a.add_argument("--codebook", help="another codebook file (default PROJECT/codebook.npz)")
    a.add_argument("--acoustic", help="another acoustic predictor (default "
                   "PROJECT/acoustic.npz)")
    a.add_argument("--record", metavar="OUT.mp4", help="record what was shown, with the sound")
    a.add_argument("--seconds", type=float, help="listen this long, then stop and report")
    a.add_argument("--report", metavar="FILE", help="with --seconds: the report as JSON "
                   "(every frame's draw time; the sound heard beside it as .wav)")
    a.add_argument("--ready-file", help=argparse.SUPPRESS)
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=cmd_live)


def cmd_live(args) -> int:
    from workbench.views.synthesis.live import run_live

    return run_live(args)
