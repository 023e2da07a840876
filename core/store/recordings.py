"""Importing a user's recordings into a project: videos with their audio, and per recording (by
file stem) a phone or word alignment or a plain transcript (``workbench import``, File > Import
recordings...).

:func:`find_recordings` plans without changing anything: the videos found (folders are
searched, files given by name are taken whatever their suffix), and for each the speech file
beside it or in ``transcripts`` and what will be done with it:

=================  =========================================================================
``.TextGrid``,     phones (and words) read as they are (:func:`core.speech.read_alignment`)
``.lab``, ``.csv``,
``.segs``
``.align``         GRID word times; phones by forced alignment within the word spans, letters
                   read as letter names (:func:`core.speech.word_spans.align_within_words`)
``.txt``           a plain transcript, aligned to phones by pocketsphinx
                   (:func:`core.speech.align`), digits read as words
(none)             the video alone
=================  =========================================================================

:func:`import_recordings` probes each video and checks its speech file, aligns what needs the
audio in worker processes (pocketsphinx per process) and adds each video as a media (``source``
attribute: the talker) with its alignment, in one transaction, as it arrives. A recording that
cannot be added or aligned (an unreadable video, a garbage alignment, an alignment longer than
its video by more than :data:`LENGTH_SLACK_FRAMES` frames) is reported by name and *not
imported* (``without_speech``: imported without an alignment, and said so); the others go on.
"""
from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.store.records import StoreError
from core.store.splits import DEFAULT_HELD_OUT, assign_split

__all__ = ["Recording", "RecordingResult", "ImportReport", "find_recordings",
           "import_recordings", "check_length", "video_error_text", "speech_problem", "VIDEO_SUFFIXES",
           "SPEECH_SUFFIXES", "LENGTH_SLACK_FRAMES"]

VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".mpg", ".mpeg", ".avi", ".mkv", ".webm", ".ts",
                  ".mts", ".m2ts", ".wmv", ".flv", ".3gp", ".ogv", ".dv", ".vob")
#: speech files by suffix, in the order they are preferred when a recording has several
SPEECH_SUFFIXES = (".textgrid", ".lab", ".segs", ".csv", ".align", ".txt")
_KIND = {".textgrid": "phones", ".lab": "phones", ".segs": "phones", ".csv": "phones",
         ".align": "words", ".txt": "transcript"}
_PLAN = {"phones": "phones read from {file}",
         "words": "phones aligned within the word times of {file}",
         "transcript": "transcript {file} aligned by pocketsphinx",
         "none": "video only (no alignment or transcript found)"}


@dataclass(frozen=True)
class Recording:
    """One recording to import: ``video``, the media ``name`` (its stem), the ``speech`` file
    and its ``kind`` (``phones``, ``words``, ``transcript`` or ``none``), and the ``plan``."""

    video: Path
    name: str
    speech: Path | None
    kind: str

    @property
    def plan(self) -> str:
        return _PLAN[self.kind].format(file=self.speech.name if self.speech else "")


@dataclass
class RecordingResult:
    """What happened to one recording: ``added`` as media, ``aligned`` (phones stored) and
    how (``alignment``), or ``error`` (one line naming the file: the recording was *not*
    imported). ``without_speech``: imported without its alignment, which failed (``note``
    says why), because the import was asked to keep such recordings."""

    name: str
    video: str
    added: bool = False
    aligned: bool = False
    alignment: str = ""
    frames: int = 0
    error: str = ""
    note: str = ""
    without_speech: bool = False


@dataclass
class ImportReport:
    """Every recording's result, and the totals (``seconds``: wall time). Every recording is
    either ``added`` or ``failed``, never both."""

    results: list[RecordingResult] = field(default_factory=list)
    seconds: float = 0.0
    workers: int = 1
    talker: str = ""
    held_out: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[RecordingResult]:
        return [r for r in self.results if r.error]

    def to_dict(self) -> dict:
        return {"recordings": len(self.results),
                "added": sum(r.added for r in self.results),
                "aligned": sum(r.aligned for r in self.results),
                "without_speech": sum(r.without_speech for r in self.results),
                "failed": len(self.failed), "seconds": round(self.seconds, 2),
                "workers": self.workers, "talker": self.talker, "held_out": self.held_out,
                "results": [asdict(r) for r in self.results]}

    def summary(self) -> str:
        """One line: how many were imported, with and without speech, and how many not."""
        d = self.to_dict()
        ws = f", {d['without_speech']} without speech" if d["without_speech"] else ""
        failed = f"; {d['failed']} not imported" if d["failed"] else ""
        return (f"imported {d['added']} of {d['recordings']} recordings ({d['aligned']} with "
                f"phone alignments{ws}){failed}")


def video_error_text(exc: BaseException, video: Path) -> str:
    """FFmpeg's error about ``video`` in words, naming the file: "bad.mp4: not a video file
    PyAV/FFmpeg can read: invalid data" instead of "[Errno 1094995529] Invalid data found
    when processing input: '/path/bad.mp4'" (:func:`core.media.video.ffmpeg_words` of the
    FFmpeg error a :class:`~core.media.VideoError` was raised from)."""
    from core.media.video import ffmpeg_words

    cause = exc.__cause__ if exc.__cause__ is not None else exc     # FFmpeg's own error
    return f"{video.name}: {ffmpeg_words(cause, video, 'video')}"


#: An alignment may run past the end of its video by this many frames (rounding, a final
#: silence); by more, the video is probably truncated and the recording is refused.
LENGTH_SLACK_FRAMES = 2


def check_length(end_s: float, info, speech: Path, video: Path) -> None:
    """:class:`StoreError` naming both lengths if an alignment ending at ``end_s`` seconds is
    longer than its video (``info``: :class:`core.media.VideoInfo`) by more than
    :data:`LENGTH_SLACK_FRAMES` frames."""
    fps = float(info.fps or 25.0)
    video_s = info.n_frames / fps
    if end_s > video_s + LENGTH_SLACK_FRAMES / fps + 1e-6:
        raise StoreError(f"{speech.name} runs to {end_s:.2f} s but {video.name} is "
                         f"{video_s:.2f} s long ({info.n_frames} frames at {fps:g} fps): "
                         "is the video truncated?")


def _speech_files(dirs: Sequence[Path]) -> dict[str, dict[str, Path]]:
    """Speech files of the folders, by stem then suffix (first folder wins): one listing per
    folder, however many recordings."""
    found: dict[str, dict[str, Path]] = {}
    for d in dirs:
        if d.is_dir():
            for f in d.iterdir():
                if f.suffix.lower() in _KIND and f.is_file():
                    found.setdefault(f.stem, {}).setdefault(f.suffix.lower(), f)
    return found


def _speech_for(video: Path, found: dict[str, dict[str, Path]]) -> tuple[Path | None, str]:
    """The preferred speech file of ``video`` (never the video itself) and its kind."""
    mine = {k: f for k, f in found.get(video.stem, {}).items() if f.resolve() != video}
    for suffix in SPEECH_SUFFIXES:
        if suffix in mine:
            return mine[suffix], _KIND[suffix]
    return None, "none"


def find_recordings(paths: Iterable[str | os.PathLike],
                    transcripts: str | os.PathLike | None = None) -> list[Recording]:
    """The recordings under ``paths`` (video files, or folders searched for files with a
    video suffix, :data:`VIDEO_SUFFIXES`), each with its speech file: same stem, beside the
    video or in ``transcripts``. :class:`StoreError` for a path that does not exist or a
    folder without videos."""
    videos: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(f for f in p.rglob("*") if f.suffix.lower() in VIDEO_SUFFIXES
                           and f.is_file())
            if not found:
                raise StoreError(f"{p}: no video files in this folder (looked for "
                                 f"{', '.join(VIDEO_SUFFIXES[:6])}, ...)")
            videos += found
        elif p.is_file():
            videos.append(p)
        else:
            raise StoreError(f"{p}: no such file or folder")
    extra = [Path(transcripts)] if transcripts is not None else []
    if extra and not extra[0].is_dir():
        raise StoreError(f"{extra[0]}: the transcripts folder does not exist")
    out, seen, listed = [], set(), {}
    for v in videos:
        v = v.resolve()
        if v in seen:
            continue
        seen.add(v)
        if v.parent not in listed:  # beside the video first, then the transcripts folder
            listed[v.parent] = _speech_files([v.parent, *extra])
        speech, kind = _speech_for(v, listed[v.parent])
        out.append(Recording(v, v.stem, speech, kind))
    return out


def _align_job(video: str, speech: str, kind: str):
    """Worker: ``(alignment, how, note, error)`` of one recording from its audio (words or
    transcript). Errors come back as text: exceptions with their own constructors do not
    survive the trip between processes."""
    try:
        return (*_align(video, speech, kind), "")
    except Exception as exc:  # noqa: BLE001 - every failure is reported by name
        return None, "", "", str(exc) or type(exc).__name__


def _transcript(speech) -> str:
    """A transcript's words (digits as words); :class:`StoreError` for a binary file."""
    from core.speech.lexicon import DIGIT_WORDS

    data = Path(speech).read_bytes()
    if b"\0" in data:
        raise StoreError(f"{Path(speech).name}: binary data (NUL bytes), not a text transcript")
    text = data.decode("utf-8", errors="replace")
    if not text.split():
        raise StoreError(f"{Path(speech).name}: the transcript is empty")
    return " ".join(DIGIT_WORDS.get(w, w) for w in text.split())


def _align(video: str, speech: str, kind: str):
    from core.media.video import read_audio
    from core.speech.alignment_files import read_grid_align
    from core.speech.forced_align import align

    samples, rate = read_audio(video)
    if kind == "words":
        from core.speech.word_spans import align_within_words

        words, end = read_grid_align(speech)
        r = align_within_words(samples, rate, words, end, letters=True)
        note = (f"{r.fallback_runs} of {r.runs} word runs split evenly (pocketsphinx found no "
                f"path): {' '.join(r.fallback_words)}") if r.fallback_runs else ""
        return r.alignment, "forced alignment within the word spans", note
    return align(samples, _transcript(speech), rate=rate), "pocketsphinx forced alignment", ""


def _read_phones(speech: Path):
    from core.speech.alignment_files import read_alignment

    return read_alignment(speech)


def _precheck(rec: Recording, info) -> tuple:
    """What can be known of a recording's speech before aligning it: (phones alignment or
    None, end seconds or None); :class:`StoreError` / ``ValueError`` if it is unusable."""
    from core.speech.alignment_files import read_grid_align

    if rec.kind == "phones":
        phones = _read_phones(rec.speech)
        check_length(phones.duration, info, rec.speech, rec.video)
        return phones, phones.duration
    end = None
    if rec.kind == "words":
        _words, end = read_grid_align(rec.speech)
        check_length(end, info, rec.speech, rec.video)
    else:
        _transcript(rec.speech)
    if not info.has_audio:
        raise StoreError(f"{rec.video.name} has no audio stream to align "
                         f"{rec.speech.name} to")
    return None, end


def speech_problem(rec: Recording, info) -> str:
    """Why a recording's speech file cannot be used, as far as it is known before aligning
    (unreadable, binary, longer than the video ``info``, no audio), or "" (the import dialog
    shows it before anything changes)."""
    if rec.kind == "none":
        return ""
    try:
        _precheck(rec, info)
    except (StoreError, ValueError, OSError) as exc:
        return str(exc)
    return ""


def import_recordings(project, recordings: Sequence[Recording], *, talker: str | None = None,
                      workers: int | None = None, held_out: float = DEFAULT_HELD_OUT,
                      without_speech: bool = False, progress: ProgressFn | None = None,
                      cancel: CancelFn | None = None) -> ImportReport:
    """Add ``recordings`` to ``project`` (a :class:`core.store.Project`) and store their
    alignments; see the module docstring. ``talker``: the ``source`` of every media (default:
    the name of the folder the recordings are in: one person per folder). ``workers``:
    alignment processes (default: the cores, at most the recordings to align). ``held_out``:
    the share of the talker's sentences held out for evaluation (:func:`assign_split`, seed 0;
    recordings that already have a split keep it). A recording whose alignment or transcript
    cannot be read or aligned, or whose alignment is longer than its video, is not imported
    (``without_speech``: imported without an alignment, and said so). A media and its
    alignment are stored in one transaction, so nothing half-done is left. Cancelling stops
    after the recording in hand; what was stored stays."""
    from core.media.video import VideoError, probe

    t0 = time.perf_counter()
    rep = Reporter(progress, cancel)
    report = ImportReport()
    if talker is None and recordings:  # one person per folder of recordings
        talker = Path(os.path.commonpath([str(r.video.parent) for r in recordings])).name
    existing = {m.name for m in project.media()}
    attributes = {"source": talker, "recording": True}
    todo: list[tuple[Recording, RecordingResult, object]] = []

    order = {id(r): k for k, r in enumerate(recordings)}
    ready: dict[int, tuple] = {}
    next_k = [0]

    def store(rec, res, info, alignment=None, how="", why=""):
        """Store in the order of ``recordings`` (media ids as listed): each recording as
        soon as every earlier one is resolved."""
        ready[order[id(rec)]] = (rec, res, info, alignment, how, why)
        while next_k[0] in ready:
            _store(*ready.pop(next_k[0]))
            next_k[0] += 1

    def resolved(rec):
        store(rec, None, None, why=None)

    def _store(rec, res, info, alignment=None, how="", why=""):
        """Add the media (with its alignment) in one transaction, or say why not."""
        if res is None:                     # resolved without anything to store
            return
        if why and not without_speech:
            res.error = why
            return
        try:
            with project._tx():
                m = project.add_media_record(
                    rec.name, kind="video", path=rec.video, n_frames=info.n_frames,
                    fps=info.fps, width=info.width, height=info.height, attributes=attributes)
                if alignment is not None:
                    project.set_alignment(m.id, alignment, rec.speech.name)
        except StoreError as exc:
            res.error = str(exc).replace(f"{project.directory}: ", "", 1)
            return
        existing.add(rec.name)
        res.added = True
        if alignment is not None:
            res.aligned, res.alignment = True, how
        elif why:
            res.without_speech, res.note = True, f"imported without speech: {why}"

    n, names = max(len(recordings), 1), set()
    for k, rec in enumerate(recordings):
        rep.step(0.3 * k / n, f"adding {rec.video.name}")
        res = RecordingResult(rec.name, str(rec.video))
        report.results.append(res)
        if rec.name in existing or rec.name in names:
            res.error = f"{rec.video}: a media named {rec.name!r} is already in the project"
            resolved(rec)
            continue
        names.add(rec.name)
        try:
            info = probe(rec.video)
        except VideoError as exc:
            res.error = video_error_text(exc, rec.video)
            resolved(rec)
            continue
        res.frames = info.n_frames
        if info.n_frames == 0:
            res.error = f"{rec.video.name}: no video frames could be read"
            resolved(rec)
            continue
        if rec.kind == "none":
            store(rec, res, info)
            continue
        try:
            phones, _end = _precheck(rec, info)
        except (StoreError, ValueError, OSError) as exc:  # format errors are ValueErrors
            store(rec, res, info, why=str(exc))
            continue
        if phones is not None:
            store(rec, res, info, phones, f"read from {rec.speech.name}")
        else:
            todo.append((rec, res, info))
    report.workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    done = 0
    if todo:
        ctx = multiprocessing.get_context("spawn")  # no fork under Qt or threads
        pending = list(todo)
        for _ in range(3):  # a crashed worker breaks the pool: the rest go again
            pending = _run_pool(pending, ctx, report.workers, rep, done, len(todo), store)
            done = len(todo) - len(pending)
            if not pending:
                break
        for rec, res, info in pending:
            store(rec, res, info, why=f"{rec.speech.name}: the aligner crashed on it "
                                      f"({rec.video.name})")
    report.talker = talker or ""
    if talker and any(r.added for r in report.results):
        report.held_out = list(assign_split(project, talker, held_out).test)
    report.seconds = time.perf_counter() - t0
    return report


def _run_pool(jobs, ctx, workers: int, rep: Reporter, done: int, total: int, store):
    """Align ``jobs`` in a process pool, storing each result as it arrives (``store``);
    returns the jobs lost to a crashed worker (to run again)."""
    lost = []
    pool = ProcessPoolExecutor(workers, mp_context=ctx)
    try:
        futures = {pool.submit(_align_job, str(r.video), str(r.speech), r.kind): (r, res, info)
                   for r, res, info in jobs}
        for fut in as_completed(futures):
            rec, res, info = futures[fut]
            try:
                alignment, how, note, error = fut.result()
            except BrokenProcessPool:
                lost.append((rec, res, info))
                continue
            done += 1
            if not error:
                try:
                    check_length(alignment.duration, info, rec.speech, rec.video)
                except StoreError as exc:
                    error = str(exc)
            if error:
                store(rec, res, info, why=f"{rec.speech.name}: cannot align it to "
                                          f"{rec.video.name} ({error})")
            else:
                store(rec, res, info, alignment, how)
                res.note = note
            rep.step(0.3 + 0.7 * done / total, f"aligned {done}/{total}: {rec.name}")
    finally:  # on Cancelled: the pending ones are dropped, the running ones finish
        pool.shutdown(wait=True, cancel_futures=True)
    return lost
