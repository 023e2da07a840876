"""Benchmark issue 24: a face from speech audio with no transcript, and live.

Run from the repository root: ``python -m bench.bench_audio_driven [--part offline|live|all]
[--project DIR] [--codebook FILE] [--audio-dir DIR] [--seconds 60]``. Prints JSON
lines:

* ``audio_driven_per``: route a's phone error rate on the codebook's held-out sentences
  against their forced alignments (the codebook's alignments), for phone decoding
  (``phones``: pocketsphinx allphone with its phone LM) and word decoding with the GRID
  grammar (``grammar``), with seconds per sentence;
* ``audio_driven_train``: training the acoustic predictor (:mod:`core.synthesis.acoustic`) on
  the codebook's training sentences: seconds (features and network), epochs, weights;
* ``audio_driven_mouth``: per row the lip landmark error ``lm`` (mouth widths), ``r_open``,
  ``open_err``, ``lip_shape`` on the held-out sentences, every row with the non-speech part
  neutral (``codebook.speech.speech_part``): ``transcript`` (unit selection, sentence-level
  search, on the forced alignment of the transcript), ``viseme`` (static viseme lookup on the
  true phones), ``phones`` / ``grammar`` (route a: the same unit selection on the recognised
  phones), ``acoustic`` (route b), ``floor`` (the original's speech part); and the goal checks;
* ``audio_driven_live``: a PulseAudio server with a null sink is started; a known recording
  (held-out sentences joined, ``--seconds`` long) is played into the sink with ``paplay``
  while ``workbench live PROJECT --acoustic FILE --json --seconds S`` listens to the sink's
  monitor as its default input: latency from sound out (the player's clock: the wall time
  ``paplay`` was started plus the sample's offset, so the player's own start-up counts
  against us) to the face drawn, median and 95th percentile, the frame rate held and
  frames dropped.

The data: GRID s1 (Cooke et al. 2006, CC BY 4.0): the project's codebook (390 sentences, 39
held out), each sentence's audio from ``--audio-dir/NAME.mpg``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CACHE = Path(tempfile.gettempdir()) / "tfw_bench_cache" / "audio_driven"
PROJECT = os.environ.get("TFW_GRID_PROJECT")      # default: bench_speech's cached GRID s1 project
CODEBOOK = os.environ.get("TFW_GRID_CODEBOOK")    # default: the project's codebook.npz
AUDIO = Path(os.environ.get("TFW_GRID_AUDIO", str(Path(__file__).resolve().parents[2]
                                                   / "shared" / "grid-s1")))


def emit(d: dict) -> None:
    print(json.dumps(d), flush=True)


def _inputs(args):
    from core.synthesis.codebook import Codebook
    from core.synthesis.sources import synthesis_inputs

    cb = Codebook.load(args.codebook)
    model = synthesis_inputs(args.project).model
    return cb, model


def acoustic_predictor(cb, args, retrain: bool = False):
    """The acoustic predictor trained on the codebook's training sentences (cached)."""
    from core.synthesis.acoustic import train_acoustic
    from core.synthesis.learned import Predictor

    CACHE.mkdir(parents=True, exist_ok=True)
    import hashlib

    key = hashlib.sha256(Path(args.codebook).read_bytes()).hexdigest()[:12]
    path = CACHE / f"acoustic_{key}.npz"
    if path.exists() and not retrain:
        return Predictor.load(path), path, False
    pred = train_acoustic(cb, lambda s: args.audio_dir / f"{s}.mpg")
    pred.save(path)
    return pred, path, True


def offline(args) -> dict:
    from core.speech.phone_recognition import phone_error_rate, recognise
    from core.synthesis.acoustic import load_audio16k, synthesize_acoustic
    from core.synthesis.evaluation import landmark_track, score, viseme_baseline
    from core.synthesis.methods import synthesize
    from core.synthesis.mouth_measures import mouth_points, mouth_scores
    from core.synthesis.speech_space import SYMBOLS, frame_labels
    from core.synthesis.evaluation import _lip_points

    cb, model = _inputs(args)
    sp, fps = cb.speech, float(cb.settings.get("fps", 25.0))
    tests = [s for s, spl in zip(cb.sentences, cb.splits) if spl == "test"]
    if args.limit:
        tests = tests[:args.limit]
    t0 = time.perf_counter()
    pred, path, trained = acoustic_predictor(cb, args, args.retrain)
    if trained:
        emit({"name": "audio_driven_train", "sentences": pred.info["sentences"],
              "frames": pred.info["frames"], "seconds": pred.info["train_seconds"],
              "feature_seconds": pred.info["feature_seconds"], "epochs": pred.info["epochs"],
              "weights": pred.n_parameters, "bytes": path.stat().st_size,
              "goal_seconds": 180, "goal_met": pred.info["train_seconds"] <= 180,
              "load_average": os.getloadavg()[0]})
    lips, corners = _lip_points(model)
    mp = mouth_points(model.scheme, model.n_points)
    rows = ("transcript", "viseme", "phones", "grammar", "acoustic", "floor")
    per = {r: [] for r in rows}
    pers = {"phones": [], "grammar": []}
    secs = {"phones": [], "grammar": [], "acoustic": []}
    for sid in tests:
        audio = args.audio_dir / f"{sid}.mpg"
        x16 = load_audio16k(audio)
        ref = cb.alignments[sid]
        segs = list(ref.phones)
        orig, poses = cb.trajectories[sid].values, cb.poses[sid]
        runs = {"transcript": synthesize(cb, segs, method="unit", selection="search",
                                         fps=fps, exclude_sentences=(sid,)).params,
                "viseme": viseme_baseline(cb, segs, fps)}
        for route, grammar in (("phones", None), ("grammar", "grid")):
            t = time.perf_counter()
            rec = recognise(x16, rate=16000, grammar=grammar)
            secs[route].append(time.perf_counter() - t)
            pers[route].append(phone_error_rate(ref, rec.alignment))
            runs[route] = synthesize(cb, list(rec.phones), method="unit", selection="search",
                                     fps=fps, exclude_sentences=(sid,)).params
        t = time.perf_counter()
        runs["acoustic"] = synthesize_acoustic(pred, cb, x16, rate=16000, fps=fps).params
        secs["acoustic"].append(time.perf_counter() - t)
        runs = {k: sp.speech_part(v) for k, v in runs.items()}
        runs["floor"] = sp.speech_part(orig)
        m = min(len(orig), *(len(v) for v in runs.values()))
        lm_o = landmark_track(model, orig[:m, :cb.n_shape], poses[:m])
        fph = np.array(SYMBOLS)[frame_labels(segs, m, fps, t0=segs[0].start)]
        for name, vals in runs.items():
            lm_s = landmark_track(model, vals[:m, :cb.n_shape], poses[:m])
            s = score(orig[:m], vals[:m], scale=cb.scale, n_shape=cb.n_shape,
                      joins=np.zeros(0, np.int64), lm_original=lm_o, lm_synth=lm_s,
                      lips=lips, corners=corners)
            s.update(mouth_scores(lm_s, lm_o, mp, fph))
            per[name].append(s)
    for route in ("phones", "grammar"):
        e = pers[route]
        tot = sum(x["substitutions"] + x["insertions"] + x["deletions"] for x in e)
        n = sum(x["reference"] for x in e)
        emit({"name": "audio_driven_per", "route": route, "sentences": len(e),
              "per": round(tot / max(n, 1), 4),
              "substitutions": sum(x["substitutions"] for x in e),
              "insertions": sum(x["insertions"] for x in e),
              "deletions": sum(x["deletions"] for x in e), "reference_phones": n,
              "seconds_per_sentence": round(float(np.median(secs[route])), 3)})
    keys = ("lm", "r_open", "open_err", "lip_shape", "rmse", "r")
    table = {name: {k: round(float(np.nanmean([s[k] for s in per[name]])), 5) for k in keys}
             for name in rows}
    lm_t = table["transcript"]["lm"]
    goals = {}
    for route in ("phones", "grammar", "acoustic"):
        goals[route] = {"within_25pct_of_transcript": table[route]["lm"] <= 1.25 * lm_t,
                        "ahead_of_viseme": table[route]["lm"] < table["viseme"]["lm"],
                        "lm_ratio_to_transcript": round(table[route]["lm"] / lm_t, 3)}
    best = min(("grammar", "acoustic", "phones"), key=lambda r: table[r]["lm"])
    out = {"name": "audio_driven_mouth", "sentences": len(tests), "rows": table,
           "goals": goals, "best_audio_only": best,
           "acoustic_ms_per_sentence": round(1e3 * float(np.median(secs["acoustic"])), 1),
           "seconds": round(time.perf_counter() - t0, 1), "data": "GRID s1 held out (CC BY 4.0)"}
    emit(out)
    return out


# ------------------------------------------------------------------ live
def _pulse(d: Path):
    exe, pactl = shutil.which("pulseaudio"), shutil.which("pactl")
    if not (exe and pactl and shutil.which("paplay")):
        return None, None
    server = f"unix:{d}/native"
    env = dict(os.environ, PULSE_RUNTIME_PATH=str(d), PULSE_STATE_PATH=str(d), HOME=str(d))
    log = open(d / "pulseaudio.log", "w")
    proc = subprocess.Popen(
        [exe, "-n", "--daemonize=no", "--exit-idle-time=-1", "--disallow-exit",
         "--use-pid-file=no", "--system=no", "--log-target=stderr",
         f"--load=module-native-protocol-unix socket={d}/native auth-anonymous=1",
         "--load=module-null-sink sink_name=bench_sink",
         # Qt lists no monitor sources as inputs: the monitor remapped as a plain source
         "--load=module-remap-source master=bench_sink.monitor source_name=bench_input"],
        env=env, stdout=log, stderr=log)
    deadline = time.monotonic() + 15
    while subprocess.run([pactl, "--server", server, "info"], capture_output=True).returncode:
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError((d / "pulseaudio.log").read_text()[-800:])
        time.sleep(0.1)
    subprocess.run([pactl, "--server", server, "set-default-source", "bench_input"],
                   check=True)
    subprocess.run([pactl, "--server", server, "set-default-sink", "bench_sink"], check=True)
    return proc, server


def known_recording(cb, args, seconds: float, path: Path) -> Path:
    """Held-out sentences one after another (``seconds`` long) as a 16 kHz wav."""
    from core.media.video import write_wav
    from core.synthesis.acoustic import load_audio16k

    tests = [s for s, spl in zip(cb.sentences, cb.splits) if spl == "test"]
    parts, n = [], 0
    while n < seconds * 16000:
        for s in tests:
            x = load_audio16k(args.audio_dir / f"{s}.mpg")
            parts.append(x)
            n += len(x)
            if n >= seconds * 16000:
                break
    x = np.concatenate(parts)[:int(seconds * 16000)]
    write_wav(path, x, 16000)
    return path


def play_paced(server: str, env: dict, wav: Path, lead: float = 1.0) -> float:
    """Write ``lead`` s of silence then ``wav`` (16 kHz) into the sink through ``pacat`` in 10
    ms blocks at the real rate (so the sink never idles and each sample's time out is known);
    returns the wall time the recording's first sample was written."""
    from core.synthesis.acoustic import load_audio16k

    x = (np.clip(load_audio16k(str(wav)), -1, 1) * 32767).astype("<i2")
    x = np.concatenate([np.zeros(int(lead * 16000), "<i2"), x, np.zeros(8000, "<i2")])
    p = subprocess.Popen(["pacat", "--server", server, "--playback", "--raw",
                          "--format=s16le", "--rate=16000", "--channels=1",
                          "--latency-msec=10", "-d", "bench_sink"], stdin=subprocess.PIPE,
                         env=env)
    block, t0 = 160, time.perf_counter()
    wall0 = time.time()
    for i in range(0, len(x), block):
        due = t0 + i / 16000.0
        while time.perf_counter() < due:
            time.sleep(0.001)
        p.stdin.write(x[i:i + block].tobytes())
        p.stdin.flush()
    p.stdin.close()
    p.wait(10)
    return wall0 + lead


def end_to_end(r: dict, known: Path, t_play: float) -> dict:
    """Latency from sound out to face drawn: the known recording found in the sound heard (by
    cross-correlation) gives each frame's time in the recording; it was played at ``t_play``
    plus that time."""
    from scipy.signal import correlate

    from core.synthesis.acoustic import load_audio16k

    heard = load_audio16k(r["captured_wav"])
    ref = load_audio16k(str(known))[:16000 * 5]
    c = correlate(heard, ref, mode="valid", method="fft")
    lag = int(np.argmax(c))
    fps = 25.0
    lat = []
    for i, drawn in r["drawn"]:
        t_rec = i / fps - lag / 16000.0            # the frame's time in the known recording
        if 0.0 <= t_rec <= len(load_audio16k(str(known))) / 16000.0:
            lat.append((drawn - (t_play + t_rec)) * 1e3)
    lat = np.array(lat)
    arr = np.array(r.get("arrivals", [[0, 0.0]]), float)
    k = np.searchsorted(arr[:, 0], lag + 1)
    onset = float(arr[min(k, len(arr) - 1), 1] - t_play) * 1e3
    return {"recording_start_arrived_ms": round(onset, 1),"latency_e2e_ms_median": round(float(np.median(lat)), 1) if len(lat) else None,
            "latency_e2e_ms_p95": round(float(np.percentile(lat, 95)), 1) if len(lat) else None,
            "latency_e2e_ms_max": round(float(lat.max()), 1) if len(lat) else None,
            "frames_during_playback": int(len(lat)), "recording_found_at_s": lag / 16000.0,
            "load_average": os.getloadavg()[0]}


def live(args) -> dict | None:
    cb, _ = _inputs(args)
    pred, ac_path, _ = acoustic_predictor(cb, args)
    with tempfile.TemporaryDirectory(prefix="bench-live-") as tmp:
        d = Path(tmp)
        proc, server = _pulse(d)
        if proc is None:
            emit({"name": "audio_driven_live", "skipped": "no pulseaudio / paplay"})
            return None
        try:
            wav = known_recording(cb, args, args.seconds, d / "known.wav")
            env = dict(os.environ, PULSE_SERVER=server, QT_QPA_PLATFORM="offscreen")
            report = d / "live.json"
            cmd = [sys.executable, "-m", "workbench", "live", str(args.project),
                   "--codebook", str(args.codebook), "--acoustic", str(ac_path),
                   "--seconds", str(args.seconds + 4.0), "--json", "--report", str(report),
                   "--ready-file", str(d / "listening")]
            if args.record:
                cmd += ["--record", str(args.record)]
            app = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)
            # wait until the live window listens, then play the known recording
            deadline = time.monotonic() + 120
            while not (d / "listening").exists():
                if app.poll() is not None or time.monotonic() > deadline:
                    break
                time.sleep(0.02)
            t_play = play_paced(server, env, wav)
            out, err = app.communicate(timeout=300)
            if app.returncode != 0:
                emit({"name": "audio_driven_live", "error": err[-1500:]})
                return None
            r = json.loads(report.read_text())
            r.update(end_to_end(r, wav, t_play))
        finally:
            proc.terminate()
            proc.wait(10)
    for k in ("drawn", "arrivals", "params"):
        r.pop(k, None)
    r["name"] = "audio_driven_live"
    r["goal"] = {"latency_ms": 200, "fps": 25, "dropped": 0}
    r["goal_met"] = bool(r.get("latency_e2e_ms_p95", 1e9) <= 200 and r.get("dropped", 1) == 0
                         and r.get("fps_held", 0) >= 24.9)
    emit(r)
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=("offline", "live", "all"), default="all")
    ap.add_argument("--project", type=Path, default=PROJECT,
                    help="a tracked GRID s1 project (default: bench_speech's, built if missing)")
    ap.add_argument("--codebook", type=Path, default=CODEBOOK,
                    help="default: the project's codebook.npz")
    ap.add_argument("--audio-dir", type=Path, default=AUDIO)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--limit", type=int, default=0, help="first N held-out sentences only")
    ap.add_argument("--retrain", action="store_true")
    ap.add_argument("--record", type=Path, help="live: also record what it showed (mp4)")
    args = ap.parse_args(argv if argv is not None else
                         (sys.argv[1:] if __name__ == "__main__" else []))
    if not args.audio_dir.is_dir():
        emit({"name": "audio_driven", "skipped": f"no GRID audio {args.audio_dir}"})
        return 0
    from bench.bench_speech import grid_project

    args.project = grid_project(args.project)
    args.codebook = args.codebook or args.project / "codebook.npz"
    if not args.codebook.exists():
        emit({"name": "audio_driven", "skipped": f"no GRID codebook {args.codebook} or "
              f"audio {args.audio_dir}"})
        return 0
    if args.part in ("offline", "all"):
        offline(args)
    if args.part in ("live", "all"):
        live(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
