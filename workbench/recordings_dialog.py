"""File > Import recordings...: videos with their audio and their alignments or transcripts.

The dialog lists what it found (:func:`core.store.find_recordings`, each video probed for its
audio in the background) with what will happen to each, and imports on Import
(:func:`core.store.import_recordings`, in a :class:`workbench.jobs.Job` on its own project
connection, with progress and Cancel). A recording whose video or speech file cannot be used is
listed as not imported, with why, before anything changes (or imported without speech, as the
user chooses); the summary's counts are what happened.
"""
from __future__ import annotations

from pathlib import Path

from PySide6 import QtCore, QtWidgets

from workbench import file_dialogs
from workbench.jobs import Job, JobBar
from workbench.table_fit import fit_columns, set_cell

__all__ = ["ImportRecordingsDialog", "VIDEO_FILTER"]

#: The file dialog's filter: every suffix the importer knows, and All files.
VIDEO_FILTER = ("Video (*.mp4 *.m4v *.mov *.mpg *.mpeg *.avi *.mkv *.webm *.ts *.mts *.m2ts "
                "*.wmv *.flv *.3gp *.ogv *.dv *.vob);;All files (*)")
COLUMNS = ("Recording", "Video", "Audio", "Alignment or transcript", "What will happen")
COLUMN_TIPS = ("The recording's name in the project (the file stem)", "The video file",
               "The video's sound track (needed to align a transcript)",
               "The phone file, word times (.align) or transcript (.txt) found beside it",
               "What Import will do with it, and why")


def _scan(paths, transcripts):
    """Job: the recordings and whether each video has audio (probe errors kept as text)."""
    def run(progress, cancel):
        from core.media import VideoError, probe
        from core.store import find_recordings
        from core.store.recordings import speech_problem, video_error_text

        recs = find_recordings(paths, transcripts)
        rows = []
        for k, r in enumerate(recs):
            if cancel():
                break
            progress(k / max(len(recs), 1), f"probing {r.video.name}")
            try:
                info = probe(r.video)
                audio = f"{info.audio_codec} {info.audio_rate} Hz" if info.has_audio else "none"
                plan, problem = r.plan, speech_problem(r, info)
            except VideoError as exc:
                text = video_error_text(exc, r.video).replace(f"{r.video.name}: ", "", 1)
                audio, plan, problem = "-", f"refused: {text}", ""
            rows.append((r, audio, plan, problem))
        progress(1.0, f"{len(rows)} recordings")
        return rows
    return run


class ImportRecordingsDialog(QtWidgets.QDialog):
    """Choose recordings, see what will happen, import them into ``session.project``.

    Signals
    -------
    imported(object) : the :class:`core.store.ImportReport` of a finished import.
    """

    imported = QtCore.Signal(object)

    def __init__(self, session, settings: QtCore.QSettings | None = None, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Import recordings")
        self.resize(900, 520)
        self.session, self.settings = session, settings
        self.paths: list[str] = []
        self.transcripts: str | None = None
        self.recordings: list = []
        lay = QtWidgets.QVBoxLayout(self)
        row = QtWidgets.QHBoxLayout()
        self.files_button = QtWidgets.QPushButton("Add files...")
        self.folder_button = QtWidgets.QPushButton("Add folder...")
        self.transcripts_button = QtWidgets.QPushButton("Transcripts folder...")
        self.without_speech = QtWidgets.QCheckBox("Import without speech when the alignment "
                                                  "fails")
        self.without_speech.setToolTip(
            "A recording whose alignment or transcript cannot be used (unreadable, longer than "
            "its video, no path found) is not imported; checked, it is imported without "
            "speech (it can be annotated and tracked, not used for synthesis)")
        self.without_speech.toggled.connect(lambda _on: self._show(self._rows))
        self._rows: list = []
        self.talker = QtWidgets.QLineEdit()
        self.talker.setPlaceholderText("talker (default: the folder's name)")
        for w in (self.files_button, self.folder_button, self.transcripts_button):
            row.addWidget(w)
        row.addWidget(QtWidgets.QLabel("Talker:"))
        row.addWidget(self.talker, 1)
        row.addWidget(self.without_speech)
        lay.addLayout(row)
        self.table = QtWidgets.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        for j, tip in enumerate(COLUMN_TIPS):
            self.table.horizontalHeaderItem(j).setToolTip(tip)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.horizontalHeader().setMinimumSectionSize(60)
        self.table.setWordWrap(False)
        fit_columns(self.table)              # every header whole, before any row too
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        lay.addWidget(self.table, 1)
        self.summary = QtWidgets.QLabel("Add video files or a folder of recordings.")
        self.summary.setWordWrap(True)
        lay.addWidget(self.summary)
        self.job_bar = JobBar()
        lay.addWidget(self.job_bar)
        buttons = QtWidgets.QDialogButtonBox()
        self.import_button = buttons.addButton("Import",
                                               QtWidgets.QDialogButtonBox.ButtonRole.AcceptRole)
        self.close_button = buttons.addButton(QtWidgets.QDialogButtonBox.StandardButton.Close)
        self.import_button.setEnabled(False)
        lay.addWidget(buttons)
        self.files_button.clicked.connect(self._add_files)
        self.folder_button.clicked.connect(self._add_folder)
        self.transcripts_button.clicked.connect(self._pick_transcripts)
        self.import_button.clicked.connect(self.start_import)
        self.close_button.clicked.connect(self.reject)

    # --- choosing ------------------------------------------------------------------------
    def _folder(self) -> str:
        return str(self.settings.value("dialogs/recordings", "")) if self.settings else ""

    def _remember(self, path: str) -> None:
        if self.settings is not None:
            self.settings.setValue("dialogs/recordings", str(Path(path).parent))

    def _add_files(self) -> None:
        files, _ = file_dialogs.get_open_file_names(self, "Recordings", self._folder(),
                                                          VIDEO_FILTER)
        if files:
            self._remember(files[0])
            self.add_paths(files)

    def _add_folder(self) -> None:
        d = file_dialogs.get_existing_directory(self, "Folder of recordings",
                                                       self._folder())
        if d:
            self._remember(d + "/")
            self.add_paths([d])

    def _pick_transcripts(self) -> None:
        d = file_dialogs.get_existing_directory(self, "Alignments and transcripts",
                                                       self._folder())
        if d:
            self.set_transcripts(d)

    def set_transcripts(self, folder: str) -> None:
        self.transcripts = folder
        self.transcripts_button.setText(f"Transcripts: {Path(folder).name}")
        self.rescan()

    def add_paths(self, paths) -> None:
        self.paths += [str(p) for p in paths if str(p) not in self.paths]
        self.rescan()

    def rescan(self) -> Job | None:
        """List the recordings of the chosen paths (in the background)."""
        if not self.paths or self.job_bar.busy():
            return None
        self.import_button.setEnabled(False)
        job = Job(_scan(list(self.paths), self.transcripts), self)
        job.succeeded.connect(self._show)
        job.failed.connect(self.summary.setText)
        return self.job_bar.run(job)

    def _show(self, rows) -> None:
        self._rows = rows
        self.recordings = [r for r, _, _, _ in rows]
        self.table.setRowCount(len(rows))
        keep = self.without_speech.isChecked()
        for i, (r, audio, plan, problem) in enumerate(rows):
            if problem:
                plan = (f"imported without speech: {problem}" if keep
                        else f"not imported: {problem}")
            cells = (r.name, r.video.name, audio, r.speech.name if r.speech else "-", plan)
            for j, text in enumerate(cells):
                set_cell(self.table, i, j, text)
        fit_columns(self.table)
        kinds = [r.kind for r in self.recordings]
        refused = sum(1 for _r, _a, plan, problem in rows
                      if plan.startswith("refused") or (problem and not keep))
        self.summary.setText(
            f"{len(rows)} recordings: {kinds.count('phones')} with phones, "
            f"{kinds.count('words')} with word times, {kinds.count('transcript')} with "
            f"transcripts, {kinds.count('none')} without"
            + (f"; {refused} will not be imported (see What will happen)." if refused
               else "."))
        self.import_button.setEnabled(bool(rows) and self.session.project is not None)

    # --- importing -----------------------------------------------------------------------
    def start_import(self) -> Job | None:
        """Import the listed recordings in the background; :attr:`imported` when done."""
        if self.session.project is None or not self.recordings or self.job_bar.busy():
            return None
        project, recs = self.session.project, list(self.recordings)
        talker = self.talker.text().strip() or None
        without_speech = self.without_speech.isChecked()

        def run(progress, cancel):
            from core.store import import_recordings

            own = project.reopen()  # SQLite connections stay in their thread
            try:
                return import_recordings(own, recs, talker=talker, progress=progress,
                                         cancel=cancel, without_speech=without_speech)
            finally:
                own.close()

        self.import_button.setEnabled(False)
        job = Job(run, self)
        job.succeeded.connect(self._done)
        job.failed.connect(lambda m: self.summary.setText(f"Import failed: {m}"))
        job.cancelled.connect(lambda: self.summary.setText(
            "Import cancelled; the recordings imported so far are in the project."))
        return self.job_bar.run(job)

    def _done(self, report) -> None:
        text = report.summary()
        lines = [f"{text[0].upper()}{text[1:]}, in {report.seconds:.1f} s."]
        lines += [f"Not imported: {r.name}: {r.error}" for r in report.failed]
        lines += [f"Without speech: {r.name}: {r.note.split(': ', 1)[-1]}"
                  for r in report.results if r.without_speech]
        self.summary.setText("\n".join(lines))
        self.import_button.setEnabled(False)   # imported: Add files or a folder to go on,
        self.paths = []                        # which lists only the new ones
        self.imported.emit(report)
