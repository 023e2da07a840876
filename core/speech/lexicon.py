"""Pronunciations of transcript words: CMUdict, and letters and digits as they are spoken.

CMUdict (the one the forced aligner uses, :func:`core.speech.sentences.load_cmudict`) gives the
first pronunciation of a word. Transcripts of read speech also hold letters spoken by name and
digits: the GRID corpus's sentences are "bin blue at f two now", where ``f`` is /eh f/ and ``a``
is the letter /ey/, not the article /ah/. With ``letters=True`` a single-letter word is read as
the letter's name (:data:`LETTER_NAMES`); digits written as numerals are read as their words
(:data:`DIGIT_WORDS`) either way.
"""
from __future__ import annotations

from core.speech.sentences import UnknownWordError, load_cmudict

__all__ = ["LETTER_NAMES", "DIGIT_WORDS", "pronounce_word", "spoken_words"]

#: The English letter names, ARPAbet (as a speaker of General American spells them).
LETTER_NAMES: dict[str, tuple[str, ...]] = {
    "a": ("EY",), "b": ("B", "IY"), "c": ("S", "IY"), "d": ("D", "IY"), "e": ("IY",),
    "f": ("EH", "F"), "g": ("JH", "IY"), "h": ("EY", "CH"), "i": ("AY",), "j": ("JH", "EY"),
    "k": ("K", "EY"), "l": ("EH", "L"), "m": ("EH", "M"), "n": ("EH", "N"), "o": ("OW",),
    "p": ("P", "IY"), "q": ("K", "Y", "UW"), "r": ("AA", "R"), "s": ("EH", "S"),
    "t": ("T", "IY"), "u": ("Y", "UW"), "v": ("V", "IY"),
    "w": ("D", "AH", "B", "AH", "L", "Y", "UW"), "x": ("EH", "K", "S"), "y": ("W", "AY"),
    "z": ("Z", "IY"),
}

#: Numerals 0-9 as the words a reader says.
DIGIT_WORDS = {"0": "zero", "1": "one", "2": "two", "3": "three", "4": "four", "5": "five",
               "6": "six", "7": "seven", "8": "eight", "9": "nine"}


def spoken_words(words: list[str]) -> list[str]:
    """``words`` with numerals 0-9 replaced by their words (``"7"`` -> ``"seven"``)."""
    return [DIGIT_WORDS.get(w, w) for w in words]


def pronounce_word(word: str, *, letters: bool = False, text: str | None = None
                   ) -> tuple[str, ...]:
    """The phones of one word (lower case): a letter's name for a single letter when
    ``letters``, else CMUdict's first pronunciation.

    Raises
    ------
    UnknownWordError
        The word is in neither table (``text``: the transcript, for the message).
    """
    w = DIGIT_WORDS.get(word, word).lower()
    if letters and w in LETTER_NAMES:
        return LETTER_NAMES[w]
    phones = load_cmudict().get(w)
    if phones is None:
        raise UnknownWordError(w, text if text is not None else word)
    return phones
