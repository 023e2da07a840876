"""Wrapper around the Festival 2.5 speech synthesiser: wav files plus phone timings.

Festival is run as ``festival -b script.scm`` on a generated Scheme script.  The binary is
looked up with :func:`shutil.which` at call time (or given as ``binary=``), so a changed
``PATH`` is honoured.  All files Festival writes go to a private temporary folder with safe
names and are then moved into place, so user paths never have to be quoted in Scheme; only
the text is, by :func:`scheme_string`.

Measured here: the kal voice emits the 39 CMUdict phones in lower case plus ``ax`` and
``pau``; a sentence costs ~10 ms inside one Festival process but each process ~0.1 s to start,
hence :func:`synthesize_many`.

Festival's diphone waveform runs 20-30 ms past the end of the last segment it reports
(the final pause's overlap-add tail, measured as near-silent).  :func:`synthesize` and
:func:`synthesize_many` therefore extend the *final* segment, when it is ``SIL``, to the end
of the audio so that the segments tile the wav exactly; no speech phone is ever moved.
:func:`read_segs` itself returns the file's times unchanged.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import threading
import wave
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from core.speech.alignment import Segment
from core.speech.alignment_files import read_segs
from core.speech.phones import SILENCE, UnknownPhoneError

__all__ = [
    "FestivalError", "FestivalNotFoundError", "INSTALL_HINT", "read_wav", "scheme_string",
    "synthesize", "synthesize_many", "festival_available", "check_festival",
]

INSTALL_HINT = "apt-get install festival festvox-kallpc16k festlex-cmu"
_MARK = "TFW-"  # prefix of the progress lines the generated script writes to stderr
_VOICE_RE = re.compile(r"^[A-Za-z0-9_]+$")
_voice_cache: dict[tuple[str, float, str], bool] = {}


class FestivalError(RuntimeError):
    """Festival failed: bad exit status, crash, timeout or missing output."""


class FestivalNotFoundError(FestivalError):
    """The festival binary or the requested voice is not installed."""

    def __init__(self, what: str) -> None:
        super().__init__(f"{what}; install it with: {INSTALL_HINT}")


# ----------------------------------------------------------------------------- file formats
_WORDS_SCM = ('(let ((wf (fopen "{0}" "w"))) (mapcar (lambda (w) (format wf "%f %f %s\\n" '
              '(item.feat w "R:SylStructure.daughter1.daughter1.segment_start") '
              '(item.feat w "R:SylStructure.daughtern.daughtern.segment_end") (item.name w))) '
              "(utt.relation.items utt 'Word)) (fclose wf))")


def read_wav(path: str | os.PathLike) -> tuple[np.ndarray, int]:
    """Read an 8, 16 or 32-bit PCM wav with the stdlib :mod:`wave` module.

    Returns
    -------
    samples : ndarray, shape (n,), float32
        Mono samples in [-1, 1) (channels are averaged).
    rate : int
        Sample rate in Hz (16000 for the kal voice).
    """
    with wave.open(os.fspath(path), "rb") as w:
        width, channels, rate = w.getsampwidth(), w.getnchannels(), w.getframerate()
        raw = w.readframes(w.getnframes())
    kinds = {1: (np.uint8, 128.0, 128.0), 2: ("<i2", 0.0, 32768.0), 4: ("<i4", 0.0, 2.0**31)}
    if width not in kinds:
        raise ValueError(f"{path}: unsupported sample width {width} bytes")
    dtype, offset, scale = kinds[width]
    x = ((np.frombuffer(raw, dtype).astype(np.float64) - offset) / scale).astype(np.float32)
    if channels > 1:
        x = x.reshape(-1, channels).mean(axis=1, dtype=np.float32)
    return x, rate


def scheme_string(text: str) -> str:
    """Quote ``text`` as a Scheme string literal for Festival.

    Backslashes and double quotes are escaped; control characters (newlines, tabs...) become
    spaces, which Festival's tokeniser treats identically.
    """
    cleaned = "".join(" " if (ord(c) < 32 or ord(c) == 127) else c for c in text)
    return '"' + cleaned.replace("\\", "\\\\").replace('"', '\\"') + '"'


# ----------------------------------------------------------------------------- binary lookup
def _run(exe: str, script: str, workdir: Path, timeout: float,
         on_mark: Callable[[str], None] | None = None) -> tuple[int, str, str]:
    """Run ``exe -b`` on ``script``; return (returncode, stdout, stderr without marks)."""
    script_path = workdir / "run.scm"
    script_path.write_text(script, encoding="utf-8")
    try:
        proc = subprocess.Popen([exe, "-b", str(script_path)], cwd=workdir,
                                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, errors="replace")
    except OSError as exc:
        raise FestivalNotFoundError(f"cannot run festival ({exe}): {exc}") from exc
    timed_out = threading.Event()
    out_chunks: list[str] = []
    reader = threading.Thread(target=lambda: out_chunks.append(proc.stdout.read()), daemon=True)
    reader.start()
    timer = threading.Timer(timeout, lambda: (timed_out.set(), proc.kill()))
    timer.start()
    err_lines: list[str] = []
    try:
        for line in proc.stderr:
            if line.startswith(_MARK):
                if on_mark is not None:
                    on_mark(line[len(_MARK):].strip())
            else:
                err_lines.append(line)
        rc = proc.wait()
    finally:
        timer.cancel()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        reader.join(timeout=5)
    stderr = "".join(err_lines).strip()
    if timed_out.is_set():
        raise FestivalError(f"festival timed out after {timeout:.0f} s; stderr: {stderr or '(empty)'}")
    return rc, "".join(out_chunks), stderr


def check_festival(*, voice: str = "kal_diphone", binary: str | os.PathLike | None = None,
                   timeout: float = 30.0) -> str:
    """Check that Festival and ``voice`` are installed; return the binary's path.

    Raises
    ------
    FestivalNotFoundError
        If the binary is not found or the voice is not in ``(voice.list)``; the message
        contains ``apt-get install festival festvox-kallpc16k festlex-cmu``.
    """
    if not _VOICE_RE.match(voice):
        raise ValueError(f"invalid Festival voice name {voice!r} (letters, digits, _ only)")
    name = os.fspath(binary) if binary is not None else "festival"
    exe = shutil.which(name)
    if exe is None:
        raise FestivalNotFoundError(f"the festival binary ({name!r}) was not found on PATH")
    key = (exe, os.path.getmtime(exe), voice)
    if key not in _voice_cache:
        script = (f'(if (member_string "{voice}" (voice.list)) (format stderr "{_MARK}VOICE-OK\\n")'
                  f' (format stderr "{_MARK}VOICE-MISSING\\n"))\n')
        marks: list[str] = []
        with tempfile.TemporaryDirectory(prefix="festival-") as tmp:
            rc, _, err = _run(exe, script, Path(tmp), timeout, marks.append)
        if "VOICE-OK" in marks:
            _voice_cache[key] = True
        elif "VOICE-MISSING" in marks:
            raise FestivalNotFoundError(f"the Festival voice {voice!r} is not installed")
        else:
            raise FestivalError(f"festival ({exe}) failed its start-up check "
                                f"(exit status {rc}); stderr: {err or '(empty)'}")
    return exe


def festival_available(*, voice: str = "kal_diphone",
                       binary: str | os.PathLike | None = None) -> bool:
    """True if :func:`check_festival` succeeds (binary and voice present)."""
    try:
        check_festival(voice=voice, binary=binary)
    except FestivalError:
        return False
    return True


def _check_text(text: str, i: int | None = None) -> None:
    if not isinstance(text, str) or not any(c.isalnum() for c in text):
        which = "" if i is None else f" #{i}"
        raise ValueError(f"text{which} {text!r} has no letters or digits; Festival crashes on "
                         "texts with nothing to say")


# ----------------------------------------------------------------------------- synthesis
def _pad_to_audio(segments: list[Segment], wav: Path) -> list[Segment]:
    """Extend a final SIL segment to the wav's duration (see the module docstring)."""
    with wave.open(str(wav), "rb") as w:
        duration = w.getnframes() / float(w.getframerate())
    if segments and segments[-1].phone == SILENCE and duration > segments[-1].end:
        segments[-1] = replace(segments[-1], end=duration)
    return segments


def synthesize_many(texts: Sequence[str], out_dir: str | os.PathLike, *,
                    stem_fmt: str = "s{:03d}", stems: Sequence[str] | None = None,
                    voice: str = "kal_diphone", binary: str | os.PathLike | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    keep_segs: bool = True, pad_to_audio: bool = True,
                    timeout: float | None = None, stretch: Sequence[float] | None = None
                    ) -> list[tuple[Path, list[Segment]]]:
    """Synthesise many sentences in ONE Festival process.

    Parameters
    ----------
    texts : sequence of str
        Sentences to speak; text ``i`` goes to ``out_dir/<stem>.wav`` (``out_dir`` is created).
    stem_fmt, stems
        Stem of text ``i`` is ``stem_fmt.format(i)`` (0-based) unless explicit unique
        ``stems`` (no path separators) are given.
    voice : str
        Festival voice name without the ``voice_`` prefix.
    binary : path, optional
        Festival executable; default ``festival``, looked up on ``PATH`` at call time.
    progress : callable(i, n), optional
        Called with ``i = 1..n`` as each sentence finishes.
    keep_segs : bool
        Also keep Festival's ``.segs`` file next to each wav.
    pad_to_audio : bool
        Extend each final ``SIL`` to the end of its wav (see the module docstring).
    timeout : float, optional
        Seconds for the whole run; default ``30 + 5 * len(texts)``.
    stretch : sequence of float, optional
        Festival's ``Duration_Stretch`` per text (1.0 = the voice's own rate; 1.2 is slower).
        With ``keep_segs`` the word timings are kept too, as ``<stem>.words`` (see
        :func:`read_words`).

    Returns
    -------
    list of (Path, list of Segment)
        Wav path (16-bit RIFF, 16 kHz mono for kal) and its segments, in input order.

    Raises
    ------
    FestivalNotFoundError, FestivalError, ValueError
    """
    texts = list(texts)
    n = len(texts)
    for i, t in enumerate(texts):
        _check_text(t, i)
    names = [stem_fmt.format(i) for i in range(n)] if stems is None else list(stems)
    bad = [s for s in names if s in ("", ".", "..") or "/" in s or os.sep in s or "\x00" in s]
    if len(names) != n or len(set(names)) != n or bad:
        raise ValueError(f"stems must be unique valid file names, one per text: {bad or names}")
    exe = check_festival(voice=voice, binary=binary)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if n == 0:
        return []
    if stretch is not None and (len(stretch) != n or not all(0.3 <= float(v) <= 3.0
                                                              for v in stretch)):
        raise ValueError(f"stretch needs one factor in [0.3, 3] per text, got {list(stretch)}")
    lines = [f"(voice_{voice})"]
    for i, t in enumerate(texts):
        if stretch is not None:
            lines.append(f"(Parameter.set 'Duration_Stretch {float(stretch[i]):.4f})")
        lines.append(f"(set! utt (utt.synth (Utterance Text {scheme_string(t)})))")
        lines.append(f"(utt.save.wave utt \"u{i:06d}.wav\" 'riff)")
        lines.append(f"(utt.save.segs utt \"u{i:06d}.segs\")")
        lines.append(_WORDS_SCM.format(f"u{i:06d}.words"))
        lines.append(f'(format stderr "{_MARK}DONE %d\\n" {i})')
    done: list[str] = []

    def on_mark(mark: str) -> None:
        done.append(mark)
        if progress is not None:
            progress(len(done), n)

    limit = 30.0 + 5.0 * n if timeout is None else float(timeout)
    results: list[tuple[Path, list[Segment]]] = []
    with tempfile.TemporaryDirectory(prefix="festival-") as tmp:
        work = Path(tmp)
        rc, stdout, stderr = _run(exe, "\n".join(lines) + "\n", work, limit, on_mark)
        if rc != 0 or len(done) != n:
            if f"voice_{voice}" in stderr and "unbound variable" in stderr:
                raise FestivalNotFoundError(f"the Festival voice {voice!r} is not installed")
            k = len(done)
            what = f" while synthesising text #{k} {texts[k]!r}" if k < n else ""
            status = f"crashed with signal {-rc}" if rc < 0 else f"exited with status {rc}"
            raise FestivalError(f"festival {status}{what}; stderr: {stderr or '(empty)'}; "
                                f"stdout: {stdout.strip()[-500:] or '(empty)'}")
        for i, stem in enumerate(names):
            wav_tmp, segs_tmp = work / f"u{i:06d}.wav", work / f"u{i:06d}.segs"
            try:
                if not wav_tmp.is_file():
                    raise FestivalError(f"festival wrote no wav; stderr: {stderr or '(empty)'}")
                segs = read_segs(segs_tmp)
            except (FestivalError, UnknownPhoneError) as exc:
                raise FestivalError(f"text #{i} {texts[i]!r}: {exc}") from exc
            if pad_to_audio:
                segs = _pad_to_audio(segs, wav_tmp)
            wav_dst = out / f"{stem}.wav"
            shutil.move(str(wav_tmp), str(wav_dst))
            if keep_segs:
                shutil.move(str(segs_tmp), str(out / f"{stem}.segs"))
                shutil.move(str(work / f"u{i:06d}.words"), str(out / f"{stem}.words"))
            results.append((wav_dst, segs))
    return results


def synthesize(text: str, wav_path: str | os.PathLike, *, voice: str = "kal_diphone",
               binary: str | os.PathLike | None = None, segs_path: str | os.PathLike | None = None,
               pad_to_audio: bool = True, timeout: float = 60.0) -> list[Segment]:
    """Speak ``text`` into the RIFF wav ``wav_path`` and return its phone segments.

    ``text`` must contain a letter or digit; ``wav_path``'s folders are created (16 kHz
    16-bit mono for kal); ``segs_path``, if given, keeps Festival's ``.segs`` file there;
    ``voice``, ``binary``, ``pad_to_audio`` and ``timeout`` are as in :func:`synthesize_many`.

    Returns
    -------
    list of Segment
        Contiguous segments from 0 to the end of the audio, starting and ending with ``SIL``.
    """
    _check_text(text)
    wav_path = Path(wav_path)
    with tempfile.TemporaryDirectory(prefix="festival-out-") as tmp:
        [(wav_tmp, segs)] = synthesize_many([text], tmp, stems=["utt"], voice=voice,
                                            binary=binary, keep_segs=True,
                                            pad_to_audio=pad_to_audio, timeout=timeout)
        wav_path.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(wav_tmp), str(wav_path))
        if segs_path is not None:
            Path(segs_path).parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(Path(tmp) / "utt.segs"), str(segs_path))
    return segs
