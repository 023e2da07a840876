"""The project store: a folder holding ``project.sqlite`` (media, landmark sets with their
provenance, alignments, models, tracks, codebooks) and content-addressed ``arrays/``; the
sample importer; integrity checks and pruning (``workbench check``).

Takes media files, landmarks, alignments, models and arrays; gives them back as rows and
arrays, every write committed before the call returns.
"""
from core.store.records import (StoreError, Media, ModelRow, TrackRow, CodebookRow, ImportSummary,
                                arrays_hash)
from core.store.content import ProjectContent
from core.store.project import (Project, LandmarkSet, SCHEMA_VERSION, MIGRATIONS, OCCLUDED, FIXED,
                                DB_NAME, ARRAYS_DIR, KINDS, PROVENANCE_KIND, BUSY_TIMEOUT_S, CHUNK)
from core.store.sample_import import import_sample, read_manifest
from core.store.check import CheckReport, check_project, PRUNE_MIN_AGE_S

__all__ = ["StoreError", "Media", "ModelRow", "TrackRow", "CodebookRow", "ImportSummary",
           "arrays_hash", "ProjectContent", "Project", "LandmarkSet", "SCHEMA_VERSION",
           "MIGRATIONS", "OCCLUDED", "FIXED", "DB_NAME", "ARRAYS_DIR", "KINDS", "PROVENANCE_KIND",
           "BUSY_TIMEOUT_S", "CHUNK", "import_sample", "read_manifest", "CheckReport",
           "check_project", "PRUNE_MIN_AGE_S"]
