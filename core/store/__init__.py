"""The project store: a folder holding ``project.sqlite`` (media, landmark sets with their
provenance, alignments, models, tracks, codebooks) and content-addressed ``arrays/``; the
sample importer; integrity checks and pruning (``workbench check``).

Takes media files, landmarks, alignments, models and arrays; gives them back as rows and
arrays, every write committed before the call returns.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "records": ["StoreError", "Media", "ModelRow", "TrackRow", "CodebookRow", "ImportSummary",
                "arrays_hash"],
    "content": ["ProjectContent"],
    "faces": ["FaceRow", "FaceStore"],
    "viewing_tests": ["ViewingTestRow", "StimulusRow", "SessionRow", "RatingRow",
                      "ViewingTestStore", "DESIGNS"],
    "project": ["Project", "LandmarkSet", "FORMAT", "SCHEMA_VERSION", "MIGRATIONS", "OCCLUDED",
                "FIXED", "DB_NAME", "ARRAYS_DIR", "KINDS", "PROVENANCE_KIND", "BUSY_TIMEOUT_S",
                "CHUNK"],
    "sample_import": ["import_sample", "read_manifest"],
    "recordings": ["Recording", "RecordingResult", "ImportReport", "find_recordings",
                   "import_recordings", "VIDEO_SUFFIXES", "SPEECH_SUFFIXES"],
    "proposals": ["spanning_frames", "propose_frames", "ProposalReport", "accept_proposal"],
    "splits": ["assign_split", "SplitSummary", "SPLITS", "DEFAULT_HELD_OUT"],
    "check": ["CheckReport", "check_project", "PRUNE_MIN_AGE_S"],
})
