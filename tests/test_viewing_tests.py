"""Viewing tests end to end in core and on the command line: designs and orders, stimuli
rendered into the project (and resumed), sessions whose ratings survive a kill, the report's
numbers against hand-computed answers, ratings imported from CSV."""
import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy import stats

from core.media.video import VideoReader, read_audio
from core.model import load_model
from core.store import Project, StoreError
from core.synthesis import Codebook, render_frames
from core.synthesis.unit_selection import mean_pose
from core.viewing import (DesignError, SessionError, StimulusSpec, TestDesign, ViewingSession,
                          build_report, condition_trajectory, create_test,
                          plan_stimuli, presentation_order, read_ratings_csv, render_stimuli,
                          viewer_seed, warp_times, write_html, write_ratings_csv)
from core.speech.alignment import Segment
from workbench.cli import main

HELD = ["s051", "s052"]


# ------------------------------------------------------------------ designs, no files
def test_stimulus_ids_hide_the_condition_and_orders_are_per_viewer_and_reproducible():
    d = TestDesign("naturalness", ["a", "b", "c", "d"], seed=7)
    specs = plan_stimuli(d)
    assert len(specs) == 20 and len({s.stimulus for s in specs}) == 20
    assert all(s.stimulus.startswith("v") and s.condition not in s.stimulus for s in specs)
    # IDs are shuffled: the condition cannot be read off the ID's position
    by_cond = {c: sorted(int(s.stimulus[1:]) for s in specs if s.condition == c)
               for c in d.conditions}
    assert by_cond["random"] != [1, 6, 11, 16]
    o1 = presentation_order(d, specs, viewer_seed(7, "ann"))
    o2 = presentation_order(d, specs, viewer_seed(7, "bob"))
    assert o1 == presentation_order(d, specs, viewer_seed(7, "ann"))
    assert o1 != o2 and sorted(sum(o1, [])) == sorted(s.stimulus for s in specs)
    assert viewer_seed(7, "ann") != viewer_seed(8, "ann")


def test_dscqs_trials_are_each_sentences_pair_in_a_drawn_order():
    d = TestDesign("dscqs", [f"s{i}" for i in range(20)], seed=1)
    specs = plan_stimuli(d)
    cond = {s.stimulus: (s.condition, s.sentence) for s in specs}
    trials = presentation_order(d, specs, 3)
    assert len(trials) == 20
    for a, b in trials:
        assert cond[a][1] == cond[b][1] and {cond[a][0], cond[b][0]} == {"unsmoothed",
                                                                          "smoothed"}
    firsts = [cond[a][0] for a, _ in trials]
    assert 3 <= firsts.count("smoothed") <= 17          # A/B order drawn, not fixed


@pytest.mark.parametrize("kw, message", [
    ({"design": "abx", "sentences": ["a"]}, "unknown design"),
    ({"design": "naturalness", "sentences": []}, "no sentences"),
    ({"design": "naturalness", "sentences": ["a"], "conditions": ["N=0"]}, "unknown condition"),
    ({"design": "dscqs", "sentences": ["a"], "conditions": ["smoothed"]}, "two"),
    ({"design": "naturalness", "sentences": ["a"], "audio": "mp3"}, "audio"),
])
def test_bad_designs_are_refused_by_name(kw, message):
    with pytest.raises(DesignError, match=message):
        TestDesign(**kw)


def test_warp_times_maps_phone_boundaries():
    src = [Segment(0.0, 0.2, "sil"), Segment(0.2, 0.5, "b"), Segment(0.5, 1.0, "aa"),
           Segment(1.0, 1.2, "sil")]
    dst = [Segment(0.0, 0.1, "sil"), Segment(0.1, 0.3, "b"), Segment(0.3, 1.3, "aa"),
           Segment(1.3, 1.4, "sil")]
    t = np.array([0.2, 0.35, 0.5, 0.75, 1.0, 1.1])
    assert np.allclose(warp_times(t, src, dst), [0.1, 0.2, 0.3, 0.8, 1.3, 1.4])
    assert np.allclose(warp_times(t, src, src), t)


# ------------------------------------------------------------------ with a project
@pytest.fixture(scope="module")
def nat(sample_store):
    """Test "nat": naturalness on both held-out sentences, rendered."""
    create_test(sample_store, "nat", TestDesign("naturalness", HELD, seed=1, break_every=4))
    out = render_stimuli(sample_store, "nat")
    assert out["rendered"] == 10
    return sample_store


def test_stimuli_are_mp4s_with_sound_showing_their_condition(nat):
    cb = Codebook.load(nat / "codebook.npz")
    with Project.open(nat) as p:
        rows = {(s.sentence, s.condition): s for s in p.stimuli("nat")}
        test = p.get_viewing_test("nat")
    assert len(rows) == 10 and all(r.sha256 for r in rows.values())
    design = TestDesign.from_dict(test.definition["design"])
    x = condition_trajectory(cb, "s051", "original", design)
    row = rows[("s051", "original")]
    with VideoReader(nat / row.file) as r:
        assert len(r) == len(x) and r.info.has_audio
        got = np.stack(list(r.iter_frames(0, len(r))))
    samples, rate = read_audio(nat / row.file)
    assert abs(len(samples) / rate - len(x) / 25.0) < 0.5
    size = tuple(json.loads((nat / "project.json").read_text())["frame_size"])
    want = np.stack(list(render_frames(load_model(nat / "model.npz"), x, n_shape=cb.n_shape,
                                       pose=mean_pose(cb), size=size)))
    err = np.abs(got.astype(float) - want.astype(float)).mean()
    assert err < 3.0                                   # H.264 at crf 20 against the render
    other = np.stack(list(VideoReader(nat / rows[("s051", "random")].file).iter_frames(0, 20)))
    assert np.abs(other.astype(float) - want[:20].astype(float)).mean() > err  # not the same


def test_render_resumes_only_what_is_missing_or_changed(nat):
    with Project.open(nat) as p:
        rows = p.stimuli("nat")
    (nat / rows[0].file).unlink()
    (nat / rows[1].file).write_bytes(b"not a video")
    out = render_stimuli(nat, "nat")
    assert (out["rendered"], out["kept"]) == (2, 8)


def test_definitions_are_checked_against_the_codebook(sample_store):
    with pytest.raises(DesignError, match="not held out"):
        create_test(sample_store, "bad", TestDesign("dscqs", ["s001"]))
    with pytest.raises(DesignError, match="not in the codebook"):
        create_test(sample_store, "bad", TestDesign("dscqs", ["nope"]))


_KILLED = textwrap.dedent("""
    import os, signal, sys
    from core.store import Project
    from core.viewing import ViewingSession
    p = Project.open(sys.argv[1])
    s = ViewingSession(p, "nat", "kim")
    for k in range(4):
        t = s.current()
        s.rate(t.stimuli[0].stimulus, 10 + k)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_a_killed_session_resumes_at_the_next_unrated_stimulus(nat):
    r = subprocess.run([sys.executable, "-c", _KILLED, str(nat)], capture_output=True,
                       env={**os.environ, "PYTHONPATH": os.getcwd()}, timeout=120)
    assert r.returncode == -signal.SIGKILL, r.stderr.decode()
    with Project.open(nat) as p:
        s = ViewingSession(p, "nat", "kim")
        assert s.resumed and s.n_rated() == 4 and s.position() == 4
        assert s.trials == presentation_order(
            s.design, [StimulusSpec(x.stimulus, x.condition, x.sentence)
                       for x in p.stimuli("nat")], viewer_seed(1, "kim"))
        assert [r.rating for r in p.ratings("nat", "kim")] == [10, 11, 12, 13]
        assert s.break_due() and not s.break_due(3)          # break_every=4
        done = {t[0] for t in s.trials[:4]}
        assert s.current().stimuli[0].stimulus not in done
        with pytest.raises(SessionError, match="not in the current trial"):
            s.rate(s.trials[0][0], 20)
        with pytest.raises(StoreError, match="already rated"):
            p.add_rating("nat", "kim", s.trials[0][0], 20)


def test_the_report_gives_hand_computed_tables(sample_store, tmp_path):
    """Three viewers x 2 sentences, conditions random / N=1 / original rated 1-6, 7-12,
    13-18 (no ties): by hand H = 12/(18*19) * 6 (3.5^2 + 9.5^2 + 15.5^2) - 3*19 = 15.1579,
    Z_random = (3.5 - 9.5) / sqrt(19 (18/6 - 1) / 12) = -3.3717, medians 3.5 / 9.5 / 15.5;
    without random H = 12/(12*13) * 6 (3.5^2 + 9.5^2) - 39 = 8.3077."""
    create_test(sample_store, "hand", TestDesign("naturalness", HELD, ["random", "N=1",
                                                                       "original"], seed=4))
    with Project.open(sample_store) as p:
        stims = p.stimuli("hand")
    base = {"random": 0, "N=1": 6, "original": 12}
    k = {c: 0 for c in base}
    lines = ["viewer,stimulus,condition,sentence,rating"]
    for viewer in ("v1", "v2", "v3"):
        for s in stims:
            k[s.condition] += 1
            lines.append(f"{viewer},{s.stimulus},{s.condition},{s.sentence},"
                         f"{base[s.condition] + k[s.condition]}")
    csv = tmp_path / "ratings.csv"
    csv.write_text("\n".join(lines) + "\n")
    assert main(["viewing-test", "import-ratings", str(sample_store), "hand", str(csv)]) == 0
    assert main(["viewing-test", "import-ratings", str(sample_store), "hand", str(csv)]) == 2
    with Project.open(sample_store) as p:
        rep = build_report(p, "hand")
    t3, t4 = rep.tables
    assert [c.condition for c in t3.result.conditions] == ["random", "N=1", "original"]
    assert t3.result.H == pytest.approx(15.1579, abs=1e-4)
    assert t3.result.p == pytest.approx(np.exp(-15.1579 / 2), rel=1e-3)   # chi2, 2 df
    assert [c.median for c in t3.result.conditions] == [3.5, 9.5, 15.5]
    assert t3.result.conditions[0].z == pytest.approx(-3.3717, abs=1e-4)
    assert t4.title == "Table 4" and t4.result.H == pytest.approx(8.3077, abs=1e-4)
    groups = rep.groups()
    assert t3.result.H == pytest.approx(stats.kruskal(*groups.values()).statistic)
    assert len(rep.dunn) == 3 and all(d.p_holm >= d.p for d in rep.dunn)
    # exports: the CSV reads back, the HTML holds the tables and the plot
    back = read_ratings_csv(write_ratings_csv(tmp_path / "out.csv", rep.ratings))
    assert sorted((r.viewer, r.stimulus, r.rating) for r in back) == sorted(
        (r.viewer, r.stimulus, r.rating) for r in rep.ratings)
    html = write_html(tmp_path / "r.html", rep).read_text()
    assert "H = 15.16" in html and "p &lt; 0.001" in html       # p < 0.001, escaped
    assert "<svg" in html and html.count("<circle") == 18      # one dot per rating
    assert "Table 3" in html and "408.04" in html              # the paper's, same layout


def test_report_of_a_dscqs_session_equals_scipy_wilcoxon(sample_store):
    create_test(sample_store, "pairs", TestDesign("dscqs", HELD, seed=2))
    render_stimuli(sample_store, "pairs")
    with Project.open(sample_store) as p:
        for viewer, offset in (("ann", 5.0), ("bob", -3.0)):
            s = ViewingSession(p, "pairs", viewer)
            while not s.done:
                for row in s.current().stimuli:
                    smooth = row.condition == "smoothed"
                    s.rate(row.stimulus, 25 + (offset if smooth else 0) +
                           (1.5 if row.sentence == "s052" else 0))
        rep = build_report(p, "pairs")
    ann = rep.paired["ann"]
    assert (ann.N, ann.n) == (2, 2)
    ref = stats.wilcoxon([30, 31.5], [25, 26.5])
    assert ann.W == ref.statistic and ann.p == pytest.approx(ref.pvalue)
    assert rep.paired["bob"].W_plus == 0.0


def test_cli_report_json_and_errors(nat, tmp_path, capsys):
    assert main(["viewing-test", "report", str(nat), "nat", "--json",
                 "--csv", str(tmp_path / "r.csv"), "--html", str(tmp_path / "r.html")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"] == "naturalness" and out["viewers"] == ["kim"]
    assert (tmp_path / "r.csv").exists() and (tmp_path / "r.html").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("viewer,stimulus,condition,sentence,rating\nq,v99,N=1,s051,20\n")
    assert main(["viewing-test", "import-ratings", str(nat), "nat", str(bad)]) == 2
    assert "bad.csv:2: test 'nat' has no stimulus 'v99'" in capsys.readouterr().err
    assert main(["viewing-test", "report", str(nat), "nope"]) == 2
    assert "no viewing test named 'nope'" in capsys.readouterr().err

