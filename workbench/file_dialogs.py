"""File dialogs that never read the files they list.

Qt's widget file dialog picks each listed file's icon and type from its MIME type, and when
the name alone does not decide it (``project.sqlite``, ``project.sqlite-wal``,
``project.sqlite-shm``) it opens the file and reads its first bytes. Closing that descriptor
drops every POSIX lock the process holds on the file, among them the SQLite locks of the
window's own project connection: another process (a ``workbench`` command) then believes it
is the last connection and removes the WAL index under the window ("disk I/O error", issue 25;
the store also keeps its WAL files since, :func:`core.store.project._persist_wal`).

:class:`NameOnlyIconProvider` chooses icons and types from names only. The functions here are
``QFileDialog``'s static functions with that provider; :func:`install` puts them in place of
``QFileDialog.getOpenFileName`` and its kin for the whole program (call it once, after the
``QApplication`` exists).
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["NameOnlyIconProvider", "get_open_file_name", "get_open_file_names",
           "get_save_file_name", "get_existing_directory", "install"]

_Mode = QtWidgets.QFileDialog.FileMode
_Accept = QtWidgets.QFileDialog.AcceptMode
_ORIGINAL: dict = {}


class NameOnlyIconProvider(QtWidgets.QFileIconProvider):
    """Folder or file icons and a type from the suffix: no file is ever opened."""

    def icon(self, what):
        if isinstance(what, QtCore.QFileInfo):
            kind = self.IconType.Folder if what.isDir() else self.IconType.File
            return super().icon(kind)
        return super().icon(what)

    def type(self, info: QtCore.QFileInfo) -> str:
        if info.isDir():
            return "Folder"
        return f"{info.suffix()} file" if info.suffix() else "File"


_PROVIDER: NameOnlyIconProvider | None = None


def _dialog(parent, caption, directory, filt, mode, accept, options):
    global _PROVIDER
    if _PROVIDER is None:
        _PROVIDER = NameOnlyIconProvider()
    dlg = QtWidgets.QFileDialog(parent, caption or "", directory or "", filt or "")
    dlg.setIconProvider(_PROVIDER)
    dlg.setFileMode(mode)
    dlg.setAcceptMode(accept)
    if options is not None:
        dlg.setOptions(options)
    # a platform's native dialog (GTK's, in this process) sniffs files' contents as well
    dlg.setOption(QtWidgets.QFileDialog.Option.DontUseNativeDialog, True)
    if mode == _Mode.Directory:
        dlg.setOption(QtWidgets.QFileDialog.Option.ShowDirsOnly, True)
    return dlg


def _run(dlg, many: bool = False):
    ok = dlg.exec() == QtWidgets.QDialog.DialogCode.Accepted
    files = dlg.selectedFiles() if ok else []
    selected = dlg.selectedNameFilter() if ok else ""
    dlg.deleteLater()
    return (files if many else (files[0] if files else "")), selected


def _args(args, kwargs, names):
    out = dict(zip(names, args))
    out.update({k: v for k, v in kwargs.items() if k in names})
    return [out.get(n) for n in names]


def get_open_file_name(*args, **kwargs):
    """``QFileDialog.getOpenFileName(parent, caption, dir, filter, selectedFilter, options)``."""
    parent, caption, d, filt, _sel, options = _args(args, kwargs, (
        "parent", "caption", "dir", "filter", "selectedFilter", "options"))
    return _run(_dialog(parent, caption, d, filt, _Mode.ExistingFile, _Accept.AcceptOpen,
                        options))


def get_open_file_names(*args, **kwargs):
    """``QFileDialog.getOpenFileNames``: (list of paths, the chosen filter)."""
    parent, caption, d, filt, _sel, options = _args(args, kwargs, (
        "parent", "caption", "dir", "filter", "selectedFilter", "options"))
    return _run(_dialog(parent, caption, d, filt, _Mode.ExistingFiles, _Accept.AcceptOpen,
                        options), many=True)


def get_save_file_name(*args, **kwargs):
    """``QFileDialog.getSaveFileName``: (path, the chosen filter)."""
    parent, caption, d, filt, _sel, options = _args(args, kwargs, (
        "parent", "caption", "dir", "filter", "selectedFilter", "options"))
    return _run(_dialog(parent, caption, d, filt, _Mode.AnyFile, _Accept.AcceptSave, options))


def get_existing_directory(*args, **kwargs) -> str:
    """``QFileDialog.getExistingDirectory(parent, caption, dir, options)``: a folder or ""."""
    parent, caption, d, options = _args(args, kwargs, ("parent", "caption", "dir", "options"))
    return _run(_dialog(parent, caption, d, None, _Mode.Directory, _Accept.AcceptOpen,
                        options))[0]


def install() -> None:
    """Make ``QFileDialog``'s static functions these, for every caller (only the first call
    does anything)."""
    cls = QtWidgets.QFileDialog
    if _ORIGINAL:                   # once: a later call must not undo a caller's own patch
        return
    for name, fn in (("getOpenFileName", get_open_file_name),
                     ("getOpenFileNames", get_open_file_names),
                     ("getSaveFileName", get_save_file_name),
                     ("getExistingDirectory", get_existing_directory)):
        _ORIGINAL.setdefault(name, getattr(cls, name))
        setattr(cls, name, staticmethod(fn))
