"""The phone set: the 39 ARPAbet phones of CMUdict plus silence, IPA, visemes, label normalisation.

Every phone label that enters the project (CMUdict pronunciations, Festival ``.segs`` files,
HTK/TIMIT label files, forced-alignment output) is mapped by :func:`normalise` onto one of the
40 symbols in :data:`PHONES`, so that codebook contexts, similarity matrices and evaluation all
speak one alphabet.

Label mapping decisions
-----------------------
Labels are matched case-insensitively after stripping whitespace.  CMUdict stress digits
(``0``, ``1``, ``2``) are removed from vowels (``AH0 -> AH``); a digit on a consonant
(``B1``) is an error.

Festival's ``radio`` phone set (used by ``kal_diphone`` and the CMU lexicon) contains the 39
CMUdict phones in lower case plus the following, mapped here to the nearest single phone:

========  ======  ==========================================================================
label     phone   reason
========  ======  ==========================================================================
``ax``    ``AH``  schwa; CMUdict writes unstressed schwa as ``AH0``.  **The only extra label
                  the kal voice actually emits** (checked on all project sentences and on
                  words chosen to provoke syllabic consonants and flaps: "button", "bottle",
                  "rhythm", "butter", "winner").
``axr``   ``ER``  r-coloured schwa; CMUdict writes it ``ER0``.
``el``    ``L``   syllabic l; CMUdict writes ``AH0 L``.  The single nearest phone is the
                  consonant (there is no vowel gesture), see :func:`expand` for the
                  two-phone CMUdict spelling.
``em``    ``M``   syllabic m (``AH0 M`` in CMUdict).
``en``    ``N``   syllabic n (``AH0 N`` in CMUdict).
``dx``    ``T``   alveolar flap; CMUdict spells flaps by orthography, mostly ``T``
                  ("butter", "water"), sometimes ``D`` ("ladder"); T and D share a viseme.
``nx``    ``N``   nasal flap ("winner").
``hv``    ``HH``  voiced h.
``pau``   ``SIL`` pause; likewise ``h#`` and ``brth`` (breath), Festival's silences.
========  ======  ==========================================================================

HTK/TIMIT style labels: ``sil``, ``sp``, ``#``, ``epi`` -> ``SIL``; ``ix -> IH``,
``ux -> UW``, ``ax-h -> AH``, ``eng -> NG`` (syllabic), and the stop closures
``bcl dcl gcl kcl pcl tcl`` -> their homorganic stop (``pcl -> P``: the lips are already
closed, which is what matters visually; a closure followed by its release therefore gives the
phone twice, and ``dcl jh`` / ``tcl ch`` give ``D JH`` / ``T CH`` -- callers reading TIMIT should
merge closure+release pairs).  Pocketsphinx's ``<sil>``, ``<s>`` and ``</s>`` -> ``SIL``.
TIMIT's glottal stop ``q`` is deliberately *not* mapped: it stands for /t/ in "button" but is
only a vowel onset elsewhere, so no single phone is honest; it raises
:class:`UnknownPhoneError` like any other unknown label.

Visemes
-------
:data:`VISEMES` is the MPEG-4 Face and Body Animation viseme set (ISO/IEC 14496-2, 14
visemes plus silence; the names are those used by OVRLipSync / OpenXR
``XR_META_face_tracking_visemes``), adapted to ARPAbet.  MPEG-4 lists the consonant classes
and one example vowel per vowel class; the remaining ARPAbet phones are assigned here:
ZH joins SH/CH/JH (postalveolar), NG joins K/G (velar), HH joins K/G (no lip gesture of its
own), Y joins I and W joins U (their vowel counterparts), ER joins RR, diphthongs go with
their onset vowel (AW, AY -> aa; OY -> O; EY -> E), AE/AH -> aa, OW -> O, UW -> U.
Bilabials {P, B, M}, labiodentals {F, V} and dentals {TH, DH} each keep their own class.
"""
from __future__ import annotations

import os
from types import MappingProxyType
from typing import Mapping

__all__ = [
    "PHONES", "VOWELS", "CONSONANTS", "SILENCE", "IPA", "VISEMES", "ALIASES",
    "UnknownPhoneError", "normalise", "expand", "viseme_of", "is_vowel",
]

SILENCE = "SIL"

VOWELS: tuple[str, ...] = (
    "AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW",
)
CONSONANTS: tuple[str, ...] = (
    "B", "CH", "D", "DH", "F", "G", "HH", "JH", "K", "L", "M", "N", "NG", "P", "R", "S",
    "SH", "T", "TH", "V", "W", "Y", "Z", "ZH",
)
#: The 39 CMUdict phones in alphabetical order, then ``SIL``.
PHONES: tuple[str, ...] = tuple(sorted(VOWELS + CONSONANTS)) + (SILENCE,)

#: IPA for display (General American values; ``SIL`` shows as ``sil``).
IPA: Mapping[str, str] = MappingProxyType({
    "AA": "ɑ", "AE": "æ", "AH": "ʌ", "AO": "ɔ", "AW": "aʊ", "AY": "aɪ", "B": "b",
    "CH": "tʃ", "D": "d", "DH": "ð", "EH": "ɛ", "ER": "ɝ", "EY": "eɪ", "F": "f", "G": "ɡ",
    "HH": "h", "IH": "ɪ", "IY": "i", "JH": "dʒ", "K": "k", "L": "l", "M": "m", "N": "n",
    "NG": "ŋ", "OW": "oʊ", "OY": "ɔɪ", "P": "p", "R": "ɹ", "S": "s", "SH": "ʃ", "T": "t",
    "TH": "θ", "UH": "ʊ", "UW": "u", "V": "v", "W": "w", "Y": "j", "Z": "z", "ZH": "ʒ",
    "SIL": "sil",
})

#: MPEG-4 visemes adapted to ARPAbet (see the module docstring): class name -> phones.
VISEMES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "sil": ("SIL",),
    "PP": ("P", "B", "M"),
    "FF": ("F", "V"),
    "TH": ("TH", "DH"),
    "DD": ("T", "D"),
    "kk": ("K", "G", "NG", "HH"),
    "CH": ("CH", "JH", "SH", "ZH"),
    "SS": ("S", "Z"),
    "nn": ("N", "L"),
    "RR": ("R", "ER"),
    "aa": ("AA", "AE", "AH", "AW", "AY"),
    "E": ("EH", "EY"),
    "I": ("IH", "IY", "Y"),
    "O": ("AO", "OW", "OY"),
    "U": ("UH", "UW", "W"),
})
_VISEME_OF = {p: name for name, members in VISEMES.items() for p in members}

_EXTRA: dict[str, str] = {
    # silences: Festival radio, HTK, TIMIT, pocketsphinx
    "pau": SILENCE, "h#": SILENCE, "brth": SILENCE, "sil": SILENCE, "sp": SILENCE,
    "#": SILENCE, "epi": SILENCE, "<sil>": SILENCE, "<s>": SILENCE, "</s>": SILENCE,
    # Festival radio phone set extras
    "ax": "AH", "axr": "ER", "el": "L", "em": "M", "en": "N", "dx": "T", "nx": "N",
    "hv": "HH",
    # TIMIT extras
    "ix": "IH", "ux": "UW", "ax-h": "AH", "axh": "AH", "eng": "NG",
    "bcl": "B", "dcl": "D", "gcl": "G", "kcl": "K", "pcl": "P", "tcl": "T",
}
#: Every accepted (lower-case, digit-free) label -> its phone.
ALIASES: Mapping[str, str] = MappingProxyType(
    {**{p.lower(): p for p in PHONES if p != SILENCE}, **_EXTRA}
)
_SYLLABIC = {"el": ("AH", "L"), "em": ("AH", "M"), "en": ("AH", "N"), "eng": ("AH", "NG")}
_VOWEL_SET = frozenset(VOWELS)


class UnknownPhoneError(ValueError):
    """A phone label that cannot be mapped onto :data:`PHONES`.

    Attributes
    ----------
    label : str
        The offending label, as given.
    path : str or None
        File the label came from, if known.
    line : int or None
        1-based line number in ``path``, if known.
    """

    def __init__(self, label: str, path: str | os.PathLike | None = None,
                 line: int | None = None, hint: str = "") -> None:
        self.label = label
        self.path = None if path is None else os.fspath(path)
        self.line = line
        where = ""
        if self.path is not None and line is not None:
            where = f" in {self.path}, line {line}"
        elif self.path is not None:
            where = f" in {self.path}"
        elif line is not None:
            where = f" at line {line}"
        msg = f"unknown phone label {label!r}{where}"
        msg += f": {hint}" if hint else "; expected one of the 39 CMUdict phones, SIL or a known alias"
        super().__init__(msg)


def _base(label: str, path, line) -> str:
    """Lower-case ``label`` and strip a stress digit from a vowel; return an :data:`ALIASES` key."""
    if not isinstance(label, str):
        raise UnknownPhoneError(repr(label), path, line, "phone labels must be strings")
    key = label.strip().lower()
    if key in ALIASES:
        return key
    if len(key) > 1 and key[-1] in "012":
        stem = key[:-1]
        if stem in ALIASES and (ALIASES[stem] in _VOWEL_SET or stem in _SYLLABIC):
            return stem
        if stem in ALIASES:
            raise UnknownPhoneError(label, path, line,
                                    "stress digits are only allowed on vowels")
    hint = ""
    if key == "q":
        hint = ("TIMIT glottal stop 'q' is ambiguous (an allophone of /t/ or a vowel onset) "
                "and is not mapped; replace it before normalising")
    raise UnknownPhoneError(label, path, line, hint)


def normalise(label: str, *, path: str | os.PathLike | None = None,
              line: int | None = None) -> str:
    """Map a CMUdict, Festival (``radio``) or HTK/TIMIT phone label onto :data:`PHONES`.

    Parameters
    ----------
    label : str
        A phone label, any case, optionally with a CMUdict stress digit on a vowel.
    path, line : optional
        Where the label came from; only used in the error message.

    Returns
    -------
    str
        One of :data:`PHONES`, e.g. ``normalise("AH0") == "AH"``, ``normalise("pau") == "SIL"``.

    Raises
    ------
    UnknownPhoneError
        For any label not listed in the module docstring.
    """
    return ALIASES[_base(label, path, line)]


def expand(label: str, *, path: str | os.PathLike | None = None,
           line: int | None = None) -> tuple[str, ...]:
    """Like :func:`normalise` but spell syllabic consonants the way CMUdict does.

    ``el -> ("AH", "L")``, ``em -> ("AH", "M")``, ``en -> ("AH", "N")``,
    ``eng -> ("AH", "NG")``; every other label gives a 1-tuple ``(normalise(label),)``.
    Use it to compare a Festival/TIMIT phone string with a CMUdict pronunciation.
    """
    key = _base(label, path, line)
    return _SYLLABIC.get(key, (ALIASES[key],))


def viseme_of(phone: str) -> str:
    """Return the :data:`VISEMES` class name of ``phone`` (any label :func:`normalise` accepts)."""
    return _VISEME_OF[normalise(phone)]


def is_vowel(phone: str) -> bool:
    """True if ``phone`` (any accepted label) normalises to one of :data:`VOWELS`."""
    return normalise(phone) in _VOWEL_SET
