"""A contact sheet of the sample talker at contrasting phones, read back from its videos.

For each category (bilabial closure, open vowel, rounding, labiodental tuck, spreading, tongue
between the teeth) the token whose centre frame shows the gesture most strongly is chosen from
the project's ground truth, its frame is read from the mp4 and the lower face is tiled with a
label (ARPAbet, IPA, the word).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from core.sample.articulation import CONTROLS
from core.speech.alignment_files import read_textgrid
from core.speech.phones import IPA

__all__ = ["CATEGORIES", "contact_sheet"]

#: (title, phones, control that shows the gesture)
CATEGORIES = (
    ("closed", ("P", "B", "M"), "closure"),
    ("open", ("AA",), "jaw"),
    ("rounded", ("UW",), "round"),
    ("tucked", ("F", "V"), "tuck"),
    ("spread", ("IY",), "spread"),
    ("tongue", ("TH", "DH"), "tongue"),
)
_FONT = Path("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.truetype(str(_FONT), size)
    except OSError:
        return ImageFont.load_default(size)


def contact_sheet(project: str | Path, out_png: str | Path, tile=(240, 200)) -> list[dict]:
    """Write the contact sheet of the sample project at ``project`` to ``out_png``.

    Returns the chosen tokens (category, phone, sentence, frame, word).
    """
    from PIL import Image, ImageDraw

    from core.media.video import VideoReader

    project = Path(project)
    manifest = json.loads((project / "project.json").read_text(encoding="utf-8"))
    sentences = manifest["sources"][0]["sentences"]
    fps = float(manifest["fps"])
    best = {c[0]: (-np.inf, None) for c in CATEGORIES}
    for s in sentences:
        truth = np.load(project / s["truth"])
        controls = truth["controls"]
        al = read_textgrid(project / s["textgrid"])
        for seg in al.phones:
            for title, phones, ctrl in CATEGORIES:
                if seg.phone not in phones:
                    continue
                i = min(int(round((seg.start + seg.end) / 2 * fps)), len(controls) - 1)
                score = controls[i, CONTROLS.index(ctrl)]
                if score > best[title][0]:
                    mid = (seg.start + seg.end) / 2
                    word = next((w.word for w in al.words if w.start <= mid < w.end), "")
                    best[title] = (score, {"category": title, "phone": seg.phone,
                                           "sentence": s["id"], "frame": i, "word": word,
                                           "video": s["video"], "truth": s["truth"]})
    tw, th = tile
    picks = [b[1] for b in best.values() if b[1] is not None]
    sheet = Image.new("RGB", (tw * 3, (th + 34) * ((len(picks) + 2) // 3)), (24, 24, 24))
    draw = ImageDraw.Draw(sheet)
    font = _font(15)
    for k, pick in enumerate(picks):
        with VideoReader(project / pick["video"]) as reader:
            frame = reader.frame(pick["frame"])
        lm = np.load(project / pick["truth"])["landmarks"][pick["frame"]]
        mouth = lm[48:68]
        cx, cy = mouth.mean(axis=0)
        half_w = max(np.ptp(mouth[:, 0]) * 0.95, np.ptp(mouth[:, 1]) * tw / th * 0.8)
        half_h = half_w * th / tw
        box = (int(cx - half_w), int(cy - half_h), int(cx + half_w), int(cy + half_h))
        crop = Image.fromarray(frame).crop(box).resize((tw, th), Image.LANCZOS)
        x0, y0 = (k % 3) * tw, (k // 3) * (th + 34)
        sheet.paste(crop, (x0, y0))
        ipa = IPA.get(pick["phone"], pick["phone"])
        label = f"{pick['category']}: {pick['phone'].lower()} /{ipa}/  \u201c{pick['word']}\u201d"
        draw.text((x0 + 6, y0 + th + 8), label, fill=(235, 235, 235), font=font)
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out_png)
    return picks
