"""Real sound out of the Synthesis preview's playback clock: a private PulseAudio server with a
null sink, ``workbench audio`` playing a 440 Hz tone through QtMultimedia, and ``parec``
recording what reached the sink. Run in subprocesses: QtMultimedia lists audio devices once per
process, and the rest of the suite runs without a sound server."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

RATE = 16000
FIX = ("scripts/system_deps.sh --test (as root) installs pulseaudio and pulseaudio-utils; "
       "make test runs it")


@pytest.fixture(scope="module")
def sound_server(tmp_path_factory):
    exe, pactl = shutil.which("pulseaudio"), shutil.which("pactl")
    if not (exe and pactl and shutil.which("parec")):
        pytest.skip(f"no PulseAudio here: {FIX}")
    d = tmp_path_factory.mktemp("pulse")
    server = f"unix:{d}/native"
    env = dict(os.environ, PULSE_RUNTIME_PATH=str(d), PULSE_STATE_PATH=str(d), HOME=str(d))
    log = open(d / "pulseaudio.log", "w")
    proc = subprocess.Popen(
        [exe, "-n", "--daemonize=no", "--exit-idle-time=-1", "--disallow-exit",
         "--use-pid-file=no", "--system=no", "--log-target=stderr",
         f"--load=module-native-protocol-unix socket={d}/native auth-anonymous=1",
         "--load=module-null-sink sink_name=workbench_test"],
        env=env, stdout=log, stderr=log)
    deadline = time.monotonic() + 15
    while subprocess.run([pactl, "--server", server, "info"], capture_output=True).returncode:
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"PulseAudio did not start: {(d / 'pulseaudio.log').read_text()[-800:]}")
        time.sleep(0.1)
    yield server
    proc.terminate()
    proc.wait(10)


def test_the_preview_plays_real_sound_and_the_picture_waits_for_it(sound_server, tmp_path):
    raw = tmp_path / "sink.raw"
    rec = subprocess.Popen(["parec", "--server", sound_server, "-d", "workbench_test.monitor",
                            "--format=s16le", f"--rate={RATE}", "--channels=1", "--raw"],
                           stdout=open(raw, "wb"), stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.3)
        env = dict(os.environ, PULSE_SERVER=sound_server, QT_QPA_PLATFORM="offscreen")
        out = subprocess.run([sys.executable, "-m", "workbench", "audio", "--json"], env=env,
                             capture_output=True, text=True, timeout=90)
        time.sleep(0.3)
    finally:
        rec.terminate()
        rec.wait(10)
    assert out.returncode == 0, out.stdout + out.stderr[-2000:]
    r = json.loads(out.stdout)
    assert r["device"] and r["player_took_sound"] and r["sound_played"], r
    # the picture follows the sound: it holds until the sound starts (it used to run ahead by
    # 0.7-1.5 s here), never steps back, reaches the last frame, and is never ahead by more
    # than sound may lag a picture unnoticed (~125 ms, ITU-R BT.1359; typically < 40 ms here)
    assert r["first_frame_ms"] >= r["start_latency_ms"] - 5, r
    assert r["frames_monotonic"] and r["last_frame"] == r["frames"] - 1, r
    assert r["video_ahead_of_audio_ms"] < 125, r
    # and the tone reached the sink
    x = np.fromfile(raw, "<i2").astype(float)
    assert len(x) > 0.8 * RATE, f"recorded {len(x) / RATE:.2f} s"
    loud = x[np.abs(x) > 1000]
    assert len(loud) > 0.5 * RATE and np.sqrt(np.mean(loud ** 2)) > 5000
    spectrum = np.abs(np.fft.rfft(x))
    assert abs(np.fft.rfftfreq(len(x), 1 / RATE)[np.argmax(spectrum)] - 440) < 3


def test_without_a_sound_server_it_says_so(tmp_path):
    env = dict(os.environ, PULSE_SERVER=f"unix:{tmp_path}/nothing-here", QT_QPA_PLATFORM="offscreen")
    out = subprocess.run([sys.executable, "-m", "workbench", "audio", "--json"], env=env,
                         capture_output=True, text=True, timeout=90)
    r = json.loads(out.stdout)
    assert out.returncode == 1 and not r["sound_played"]
    assert "silently" in r["note"] or r["device_note"]
