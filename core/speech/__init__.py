"""Speech: the phone set (ARPAbet-39 plus silence, IPA, visemes), phone and word alignments
and their files (Praat TextGrid, HTK ``.lab``, CSV, Festival ``.segs``), Festival synthesis,
pocketsphinx forced alignment, the sentence list and CMUdict pronunciations.

Takes text, or audio with its transcript; gives an :class:`Alignment` (phones and words on a
time axis) and audio. Stands on :mod:`core.media` only.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "phones": ["PHONES", "VOWELS", "CONSONANTS", "SILENCE", "IPA", "VISEMES", "ALIASES",
               "UnknownPhoneError", "normalise", "expand", "viseme_of", "is_vowel"],
    "alignment": ["Segment", "Word", "Alignment", "AlignmentError", "AlignmentFormatError",
                  "TOLERANCE"],
    "alignment_files": ["read_alignment", "write_alignment", "read_textgrid", "write_textgrid",
                        "read_lab", "write_lab", "read_csv_alignment", "write_csv_alignment",
                        "read_segs_alignment", "read_segs", "read_words", "SegsFormatError",
                        "read_grid_align"],
    "sentences": ["Sentence", "UnknownWordError", "TRAIN_COUNT", "DEFAULT_PATH",
                  "load_sentences", "words_of", "pronounce", "phone_sequence", "phone_coverage",
                  "phone_contexts", "cmudict_path", "load_cmudict"],
    "lexicon": ["LETTER_NAMES", "DIGIT_WORDS", "pronounce_word", "spoken_words"],
    "festival": ["FestivalError", "FestivalNotFoundError", "INSTALL_HINT", "read_wav",
                 "scheme_string", "synthesize", "synthesize_many", "festival_available",
                 "check_festival"],
    "forced_align": ["align", "AlignmentFailed", "get_decoder", "SAMPLE_RATE", "FRAME",
                     "BoundaryReport", "compare_boundaries", "boundary_errors"],
    "word_spans": ["align_within_words", "WordSpanResult", "JOIN_S"],
})
