"""The sentence-level unit search (core.synthesis.sentence_search): the dynamic programme
against brute force, contiguous recorded units preferred, distinct paths; and through
synthesize_parameters on the sample talker."""
import itertools

import numpy as np
import pytest

from core.synthesis.sentence_search import search_paths, search_units


def _problem(seed=0, G=4, M=3, d=2):
    rng = np.random.default_rng(seed)
    n = G * M
    cands = [np.arange(k * M, (k + 1) * M) for k in range(G)]
    costs = [rng.random(M) for _ in range(G)]
    bounds = tuple(rng.normal(size=(n, d)) for _ in range(4))
    sentence = rng.integers(0, 3, n)
    token = rng.integers(0, 5, n)
    return cands, costs, np.full(G, 0.1), sentence, token, bounds


def _path_cost(path, cands, costs, durations, sentence, token, bounds, w_join=0.4, w_vel=0.1):
    zs0, zs1, v0, v1 = bounds
    total = sum(costs[k][list(cands[k]).index(j)] for k, j in enumerate(path))
    for k in range(1, len(path)):
        a, b = path[k - 1], path[k]
        if sentence[a] == sentence[b] and token[a] + 1 == token[b]:
            continue
        total += w_join + np.sqrt(((zs1[a] - zs0[b]) ** 2).mean()) \
            + w_vel * np.sqrt((((v1[a] - v0[b]) * durations[k]) ** 2).mean())
    return total


@pytest.mark.parametrize("seed", range(5))
def test_the_search_finds_the_cheapest_path(seed):
    cands, costs, dur, sent, tok, bounds = _problem(seed)
    best = min(itertools.product(*cands), key=lambda p: _path_cost(p, cands, costs, dur, sent,
                                                                   tok, bounds))
    got = search_units(cands, costs, dur, sentence=sent, token=tok, bounds=bounds)
    assert _path_cost(got, cands, costs, dur, sent, tok, bounds) == pytest.approx(
        _path_cost(best, cands, costs, dur, sent, tok, bounds))


def test_units_recorded_together_win_over_slightly_better_targets():
    # two phones; candidate 0 -> 2 were contiguous in recording 7, 1 -> 3 were not
    cands = [np.array([0, 1]), np.array([2, 3])]
    costs = [np.array([0.30, 0.20]), np.array([0.30, 0.20])]
    sentence, token = np.array([7, 8, 7, 9]), np.array([4, 0, 5, 0])
    bounds = tuple(np.zeros((4, 2)) for _ in range(4))
    assert search_units(cands, costs, np.full(2, 0.1), sentence=sentence, token=token,
                        bounds=bounds) == [0, 2]
    # with no join cost the better targets win
    assert search_units(cands, costs, np.full(2, 0.1), sentence=sentence, token=token,
                        bounds=bounds, w_join=0.0) == [1, 3]


def test_several_paths_are_distinct_and_the_first_is_the_best():
    cands, costs, dur, sent, tok, bounds = _problem(3, G=5, M=4)
    paths = search_paths(cands, costs, dur, n_paths=3, sentence=sent, token=tok, bounds=bounds)
    assert paths[0] == search_units(cands, costs, dur, sentence=sent, token=tok, bounds=bounds)
    assert len({tuple(p) for p in paths}) == 3


def test_search_through_the_synthesiser_on_the_sample(sample_store):
    from core.synthesis import Codebook
    from core.synthesis.methods import synthesize

    cb = Codebook.load(sample_store / "codebook.npz")
    assert cb.speech is not None
    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    segs = list(cb.alignments[sid].phones)
    res = synthesize(cb, segs, exclude_sentences=(sid,))
    assert res.settings["method"] == "search" and res.settings["n_best"] == 5
    assert len(res.choices) == len(segs)
    for ch in res.choices:                       # weights: each unit's share of the 5 paths
        assert sum(e.weight for e in ch.examples) == pytest.approx(1.0)
        assert sid not in {e.sentence for e in ch.examples}
    # contiguity: most consecutive phones of the best path come from one recording in order
    o = cb.observations
    first = [ch.examples[0] for ch in res.choices]
    runs = sum(a.sentence == b.sentence and a.token + 1 == b.token
               for a, b in zip(first, first[1:]))
    assert runs >= len(first) // 3
    # the non-speech part rests at the neutral values
    np.testing.assert_allclose(cb.speech.other_coords(res.unsmoothed), 0.0, atol=1e-9)
