"""Lazy package exports: a stage's ``__init__`` names its public API without importing it.

``from core.model import FaceModel`` imports :mod:`core.model.face_model` on first use only, so
importing one module of a stage never imports the rest of it (quick start-up, and no
partly initialised packages when two threads import different stages at once).
"""
from __future__ import annotations

from importlib import import_module
from typing import Callable


def lazy_exports(package: str, modules: dict[str, list[str]]
                 ) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` for ``package`` exporting ``modules``: submodule
    name -> the public names it defines."""
    where = {name: module for module, names in modules.items() for name in names}
    namespace = import_module(package).__dict__

    def __getattr__(name: str) -> object:
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f"{package}.{where[name]}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__, list(where)
