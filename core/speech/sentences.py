"""The project's training / held-out sentences and CMUdict pronunciations.

``sample_data/sentences.txt`` holds one sentence per line; lines starting with ``#`` and blank
lines are ignored.  The first :data:`TRAIN_COUNT` sentences form the training split (the
synthesis codebook is built from them), the rest are held out for evaluation.

Pronunciations come from the CMUdict shipped in the pocketsphinx wheel
(``cmudict-en-us.dict``, the dictionary the forced aligner uses), first pronunciation of each
word, phones normalised with :func:`core.speech.normalise`.
"""
from __future__ import annotations

import functools
import os
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Literal, Union

from core.speech.phones import PHONES, SILENCE, normalise

__all__ = [
    "Sentence", "UnknownWordError", "TRAIN_COUNT", "DEFAULT_PATH", "load_sentences",
    "words_of", "pronounce", "phone_sequence", "phone_coverage", "phone_contexts",
    "cmudict_path", "load_cmudict",
]

TRAIN_COUNT = 50
DEFAULT_PATH = Path(__file__).resolve().parents[2] / "sample_data" / "sentences.txt"
_WORD_RE = re.compile(r"[A-Za-z0-9]+(?:'[A-Za-z]+)*")


@dataclass(frozen=True)
class Sentence:
    """One corpus sentence.

    Attributes
    ----------
    index : int
        1-based position among the sentences of the file (comments and blanks not counted).
    text : str
        The sentence as written.
    split : {'train', 'test'}
        ``'train'`` for the first :data:`TRAIN_COUNT` sentences, ``'test'`` after.
    """

    index: int
    text: str
    split: Literal["train", "test"]


class UnknownWordError(ValueError):
    """A word that is not in the pronunciation dictionary.

    Attributes
    ----------
    word : str
        The word (lower case, as looked up).
    text : str or None
        The text it came from.
    """

    def __init__(self, word: str, text: str | None = None) -> None:
        self.word = word
        self.text = text
        ctx = f" (in {text!r})" if text is not None else ""
        super().__init__(f"word {word!r} is not in the CMU pronouncing dictionary{ctx}; "
                         "rephrase it or spell numbers out in words")


def load_sentences(path: str | os.PathLike | None = None) -> list[Sentence]:
    """Read the sentence file (default :data:`DEFAULT_PATH`).

    Returns
    -------
    list of Sentence
        In file order; the first :data:`TRAIN_COUNT` are ``'train'``, the rest ``'test'``.
    """
    path = DEFAULT_PATH if path is None else Path(path)
    out: list[Sentence] = []
    for raw in Path(path).read_text(encoding="utf-8").splitlines():
        text = raw.strip()
        if not text or text.startswith("#"):
            continue
        index = len(out) + 1
        out.append(Sentence(index, text, "train" if index <= TRAIN_COUNT else "test"))
    return out


def cmudict_path() -> Path:
    """Path of ``cmudict-en-us.dict`` inside the pocketsphinx wheel."""
    import pocketsphinx

    model = Path(pocketsphinx.get_model_path())
    for cand in (model / "en-us" / "cmudict-en-us.dict", model / "cmudict-en-us.dict"):
        if cand.is_file():
            return cand
    raise FileNotFoundError(f"cmudict-en-us.dict not found under {model}")


@functools.lru_cache(maxsize=4)
def load_cmudict(path: str | None = None) -> dict[str, tuple[str, ...]]:
    """Load a CMUdict file: lower-case word -> first pronunciation (normalised phones).

    Alternative pronunciations (``word(2)``) are skipped; comments after ``#`` are ignored.
    """
    p = Path(path) if path is not None else cmudict_path()
    table: dict[str, tuple[str, ...]] = {}
    with open(p, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            word, *phones = line.split()
            word = word.lower()
            if word.endswith(")") or word in table:
                continue
            table[word] = tuple(normalise(ph, path=p, line=lineno) for ph in phones)
    return table


def words_of(text: str) -> list[str]:
    """Split ``text`` into lower-case words (letters/digits with inner apostrophes)."""
    return [w.lower() for w in _WORD_RE.findall(text)]


def pronounce(text: str) -> list[str]:
    """Phones of ``text`` from CMUdict, word by word (first pronunciations, no silences).

    Raises
    ------
    UnknownWordError
        For the first word that is not in the dictionary.
    """
    table = load_cmudict()
    phones: list[str] = []
    for word in words_of(text):
        try:
            phones.extend(table[word])
        except KeyError:
            raise UnknownWordError(word, text) from None
    return phones


SentenceLike = Union[Sentence, str]


def _text(s: SentenceLike) -> str:
    return s.text if isinstance(s, Sentence) else s


def phone_sequence(sentence: SentenceLike) -> list[str]:
    """:func:`pronounce` with ``SIL`` added at both ends (the sentence in isolation)."""
    return [SILENCE, *pronounce(_text(sentence)), SILENCE]


def phone_coverage(sentences: Iterable[SentenceLike]) -> dict[str, int]:
    """Count each of the 39 speech phones over ``sentences`` (zeros included, PHONES order)."""
    counts = Counter(p for s in sentences for p in pronounce(_text(s)))
    return {p: counts.get(p, 0) for p in PHONES if p != SILENCE}


def phone_contexts(sentences: Iterable[SentenceLike]) -> dict[str, set[tuple[str, str]]]:
    """Distinct (left, right) neighbour pairs of each speech phone (``SIL`` at sentence ends).

    Word boundaries inside a sentence are not silences: neighbours run across words, as in
    connected speech.
    """
    ctx: dict[str, set[tuple[str, str]]] = {p: set() for p in PHONES if p != SILENCE}
    for s in sentences:
        seq = phone_sequence(s)
        for left, mid, right in zip(seq, seq[1:], seq[2:]):
            ctx[mid].add((left, right))
    return ctx
