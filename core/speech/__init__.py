"""Speech: the phone set (ARPAbet-39 plus silence, IPA, visemes), phone and word alignments
and their files (Praat TextGrid, HTK ``.lab``, CSV, Festival ``.segs``), Festival synthesis,
pocketsphinx forced alignment, the sentence list and CMUdict pronunciations.

Takes text, or audio with its transcript; gives an :class:`Alignment` (phones and words on a
time axis) and audio. Stands on :mod:`core.media` only.
"""
from core.speech.phones import (PHONES, VOWELS, CONSONANTS, SILENCE, IPA, VISEMES, ALIASES,
                                UnknownPhoneError, normalise, expand, viseme_of, is_vowel)
from core.speech.alignment import (Segment, Word, Alignment, AlignmentError, AlignmentFormatError,
                                   TOLERANCE)
from core.speech.alignment_files import (read_alignment, write_alignment, read_textgrid,
                                         write_textgrid, read_lab, write_lab, read_csv_alignment,
                                         write_csv_alignment, read_segs_alignment, read_segs,
                                         read_words, SegsFormatError)
from core.speech.sentences import (Sentence, UnknownWordError, TRAIN_COUNT, DEFAULT_PATH,
                                   load_sentences, words_of, pronounce, phone_sequence,
                                   phone_coverage, phone_contexts, cmudict_path, load_cmudict)
from core.speech.festival import (FestivalError, FestivalNotFoundError, INSTALL_HINT, read_wav,
                                  scheme_string, synthesize, synthesize_many, festival_available,
                                  check_festival)
from core.speech.forced_align import (align, AlignmentFailed, get_decoder, SAMPLE_RATE, FRAME,
                                      BoundaryReport, compare_boundaries, boundary_errors)

__all__ = ["PHONES", "VOWELS", "CONSONANTS", "SILENCE", "IPA", "VISEMES", "ALIASES",
           "UnknownPhoneError", "normalise", "expand", "viseme_of", "is_vowel", "Segment", "Word",
           "Alignment", "AlignmentError", "AlignmentFormatError", "TOLERANCE", "read_alignment",
           "write_alignment", "read_textgrid", "write_textgrid", "read_lab", "write_lab",
           "read_csv_alignment", "write_csv_alignment", "read_segs_alignment", "read_segs",
           "read_words", "SegsFormatError", "Sentence", "UnknownWordError", "TRAIN_COUNT",
           "DEFAULT_PATH", "load_sentences", "words_of", "pronounce", "phone_sequence",
           "phone_coverage", "phone_contexts", "cmudict_path", "load_cmudict", "FestivalError",
           "FestivalNotFoundError", "INSTALL_HINT", "read_wav", "scheme_string", "synthesize",
           "synthesize_many", "festival_available", "check_festival", "align", "AlignmentFailed",
           "get_decoder", "SAMPLE_RATE", "FRAME", "BoundaryReport", "compare_boundaries",
           "boundary_errors"]
