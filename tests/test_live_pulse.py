"""Live mode end to end through real sound: a private PulseAudio server with a null sink whose
monitor is the default input, a known recording (a GRID s1 clip, CC BY 4.0) written into the
sink at the real rate while ``workbench live`` listens (the set-up of
``bench/bench_audio_driven.py --part live``). The face drawn moves with the recording, frame
for frame the face the same sound gives from a file, and the latency from sound out to face
drawn is measured. Behaviour, not speed: the figures are the benchmark's. Run in a
subprocess: QtMultimedia lists audio devices once per process."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:           # the benchmark's PulseAudio set-up and player
    sys.path.insert(0, str(ROOT))
CLIP = ROOT / "sample_data" / "grid-s1" / "bbaf3s.mpg"
FIX = ("scripts/system_deps.sh --test (as root) installs pulseaudio and pulseaudio-utils; "
       "make test runs it")


@pytest.fixture(scope="module")
def project(sample_store, tmp_path_factory):
    """A copy of the sample project with its acoustic predictor trained."""
    from core.synthesis.acoustic import train_project_acoustic

    d = tmp_path_factory.mktemp("live") / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("viewing"))
    train_project_acoustic(d, max_epochs=10)
    return d


@pytest.fixture(scope="module")
def pulse(tmp_path_factory):
    from bench.bench_audio_driven import _pulse

    if not (shutil.which("pulseaudio") and shutil.which("pactl") and shutil.which("pacat")):
        pytest.skip(f"no PulseAudio here: {FIX}")
    d = tmp_path_factory.mktemp("pulse")
    proc, server = _pulse(d)
    if proc is None:
        pytest.skip(f"no PulseAudio here: {FIX}")
    yield server
    proc.terminate()
    proc.wait(10)


def test_the_live_face_moves_with_a_recording_played_into_the_input(project, pulse, tmp_path):
    from bench.bench_audio_driven import end_to_end, play_paced
    from core.media.video import write_wav
    from core.synthesis.acoustic import load_audio16k, project_acoustic, synthesize_acoustic
    from core.synthesis.codebook import Codebook

    if not CLIP.exists():
        pytest.skip("sample_data/grid-s1 is not here")
    known = tmp_path / "known.wav"
    x = load_audio16k(str(CLIP))
    write_wav(known, x, 16000)
    env = dict(os.environ, PULSE_SERVER=pulse, QT_QPA_PLATFORM="offscreen")
    report, ready = tmp_path / "live.json", tmp_path / "listening"
    app = subprocess.Popen([sys.executable, "-m", "workbench", "live", str(project),
                            "--seconds", "8", "--json", "--report", str(report),
                            "--ready-file", str(ready), "--record", str(tmp_path / "shown.mp4")],
                           env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not ready.exists() and app.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert ready.exists(), app.communicate(timeout=60)[1][-2000:]
    t_play = play_paced(pulse, env, known, lead=1.0)
    out, err = app.communicate(timeout=180)
    assert app.returncode == 0, err[-2000:]
    r = json.loads(report.read_text())
    summary = json.loads(out)
    assert "params" not in summary and summary["frames"] == r["frames"]

    # the recording reached the program: it is in the sound heard (sample for sample over
    # stretches; the paced player may underrun under load, which inserts short gaps)
    heard = load_audio16k(r["captured_wav"])
    e = end_to_end(r, known, t_play)
    lag = int(round(e["recording_found_at_s"] * 16000))
    assert len(heard) >= lag + len(x)
    best = 0.0
    for a in range(0, len(x) - 8000, 4000):
        ref = x[a:a + 8000]
        win = heard[max(lag + a - 1600, 0):lag + a + 9600]
        c = np.correlate(win, ref, "valid")
        k = int(np.argmax(c))
        best = max(best, float(np.corrcoef(win[k:k + 8000], ref)[0, 1]))
    assert best > 0.98, best

    # one face per frame of sound, each the face the same sound gives from a file
    idx = np.array([i for i, _ in r["drawn"]])
    assert len(idx) + r["dropped"] >= 0.95 * r["sound_seconds"] * 25
    assert np.all(np.diff(idx) > 0)
    cb = Codebook.load(project / "codebook.npz")
    pred, why = project_acoustic(project, cb)
    assert why is None
    ref = synthesize_acoustic(pred, cb, heard, rate=16000).params
    live = np.array(r["params"])
    keep = idx < len(ref) - 3                 # the file's last frames repeat its end
    # (float32 rounding: within 0.1% of each parameter's range)
    assert np.all(np.abs(live[keep] - ref[idx[keep]]) <= 1e-3 * np.ptp(ref, axis=0) + 1e-4)

    # the face moves with the speech, and is still in the silence before it
    t = idx / 25.0 - lag / 16000.0
    speech, before = (t > 0.3) & (t < len(x) / 16000 - 0.3), t < -0.3
    assert speech.sum() > 40 and before.sum() > 10
    moving = np.abs(np.diff(live, axis=0)).sum(axis=1)
    assert np.median(moving[speech[1:]]) > 3 * np.median(moving[before[1:]]) + 1e-6

    # the latency from sound out to face drawn is measured for every frame of the recording
    assert e["frames_during_playback"] >= 0.9 * len(x) / 16000 * 25
    assert 0 < e["latency_e2e_ms_median"] <= e["latency_e2e_ms_p95"] <= e["latency_e2e_ms_max"]
    assert r["latency_app_ms_median"] >= r["lookahead_ms"]
    assert r["warm_up_s"] > 0 and r["resyncs"] >= 0

    # what was shown was recorded: a frame per face drawn, with the sound heard
    import av

    with av.open(str(tmp_path / "shown.mp4")) as f:
        assert f.streams.video and f.streams.audio
        n_video = sum(1 for _ in f.decode(video=0))
    with av.open(str(tmp_path / "shown.mp4")) as f:
        sound = np.concatenate([fr.to_ndarray().reshape(-1) for fr in f.decode(audio=0)])
        rate = f.streams.audio[0].rate
    assert r["recorded_frames"] == n_video and abs(n_video - len(idx)) <= 2
    assert abs(len(sound) / rate - n_video / 25.0) < 0.3
    assert np.abs(sound).max() > 0
