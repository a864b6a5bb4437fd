"""Figures of a run (``error.png``, ``compare.png``) drawn as arrays.

Each figure is an ``(H, W, 3)`` uint8 array composed with Pillow: panels of
pixels at an integer scale, colour bars and text in Pillow's default font.
No plotting library is involved, so a figure of a 1024 x 1024 frame costs
about what encoding its PNG costs.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

__all__ = ["INFERNO", "BACKGROUND", "pool", "colour", "heatmap_figure", "compare_figure"]

#: the perceptually uniform "inferno" colour map, 256 sRGB entries (the
#: values of matplotlib's table, rounded to 8 bits; tests/test_figures.py)
INFERNO = np.frombuffer(bytes.fromhex(
    '00000401000501010601010802010a02020c02020e03021004031204031405041706041907051b08051d09061f0a0722'
    '0b07240c08260d08290e092b10092d110a30120a32140b34150b37160b39180c3c190c3e1b0c411c0c431e0c451f0c48'
    '210c4a230c4c240c4f260c51280b53290b552b0b572d0b592f0a5b310a5c320a5e340a5f3609613809623909633b0964'
    '3d09653e0966400a67420a68440a68450a69470b6a490b6a4a0c6b4c0c6b4d0d6c4f0d6c510e6c520e6d540f6d550f6d'
    '57106e59106e5a116e5c126e5d126e5f136e61136e62146e64156e65156e67166e69166e6a176e6c186e6d186e6f196e'
    '71196e721a6e741a6e751b6e771c6d781c6d7a1d6d7c1d6d7d1e6d7f1e6c801f6c82206c84206b85216b87216b88226a'
    '8a226a8c23698d23698f24699025689225689326679526679727669827669a28659b29649d29649f2a63a02a63a22b62'
    'a32c61a52c60a62d60a82e5fa92e5eab2f5ead305dae305cb0315bb1325ab3325ab43359b63458b73557b93556ba3655'
    'bc3754bd3853bf3952c03a51c13a50c33b4fc43c4ec63d4dc73e4cc83f4bca404acb4149cc4248ce4347cf4446d04545'
    'd24644d34743d44842d54a41d74b3fd84c3ed94d3dda4e3cdb503bdd513ade5238df5337e05536e15635e25734e35933'
    'e45a31e55c30e65d2fe75e2ee8602de9612bea632aeb6429eb6628ec6726ed6925ee6a24ef6c23ef6e21f06f20f1711f'
    'f1731df2741cf3761bf37819f47918f57b17f57d15f67e14f68013f78212f78410f8850ff8870ef8890cf98b0bf98c0a'
    'f98e09fa9008fa9207fa9407fb9606fb9706fb9906fb9b06fb9d07fc9f07fca108fca309fca50afca60cfca80dfcaa0f'
    'fcac11fcae12fcb014fcb216fcb418fbb61afbb81dfbba1ffbbc21fbbe23fac026fac228fac42afac62df9c72ff9c932'
    'f9cb35f8cd37f8cf3af7d13df7d340f6d543f6d746f5d949f5db4cf4dd4ff4df53f4e156f3e35af3e55df2e661f2e865'
    'f2ea69f1ec6df1ed71f1ef75f1f179f2f27df2f482f3f586f3f68af4f88ef5f992f6fa96f8fb9af9fc9dfafda1fcffa4'
), dtype=np.uint8).reshape(256, 3)

#: uncovered pixels of a heat map
BACKGROUND = (0x20, 0x30, 0x40)
#: the size a figure shows a frame at: larger frames are pooled to it,
#: smaller ones scaled up to it by an integer factor
VIEW = 512
_PAD, _BAR, _TEXT = 12, 16, (0, 0, 0)


def _font(size: int):
    return ImageFont.load_default(size=size)


def pool(field: np.ndarray, factor: int, how: str) -> np.ndarray:
    """``(H, W, ...)`` float64 values pooled over ``factor x factor``
    blocks (edge blocks padded with NaN): ``how="max"`` keeps each block's
    largest finite value, so that no worst pixel is lost; ``"mean"`` its
    mean. A block without a finite value is NaN."""
    if factor == 1:
        return field
    h, w = field.shape[:2]
    ph, pw = -(-h // factor) * factor, -(-w // factor) * factor
    padded = np.full((ph, pw, *field.shape[2:]), np.nan)
    padded[:h, :w] = field
    finite = np.isfinite(padded)
    # a strided view per place in the block: elementwise work on whole
    # arrays, where a reduction over a short axis would crawl
    views = [(i, j) for i in range(factor) for j in range(factor)]
    covered = np.zeros(finite[::factor, ::factor].shape, dtype=bool)
    for i, j in views:
        covered |= finite[i::factor, j::factor]
    if how == "max":
        values = np.where(finite, padded, -np.inf)
        out = values[::factor, ::factor].copy()
        for i, j in views[1:]:
            np.maximum(out, values[i::factor, j::factor], out=out)
    else:
        values = np.where(finite, padded, 0.0)
        out = np.zeros(covered.shape)
        count = np.zeros(covered.shape)
        for i, j in views:
            out += values[i::factor, j::factor]
            count += finite[i::factor, j::factor]
        out /= np.maximum(count, 1)
    return np.where(covered, out, np.nan)


def colour(field: np.ndarray, top: float) -> np.ndarray:
    """``(H, W)`` values in ``[0, top]`` (NaN: not covered) as ``(H, W, 3)``
    uint8 colours of :data:`INFERNO`, NaN as :data:`BACKGROUND`."""
    covered = np.isfinite(field)
    level = np.clip(np.where(covered, field, 0.0) / max(top, 1e-300), 0.0, 1.0)
    rgb = INFERNO[np.round(level * 255).astype(np.intp)]
    rgb[~covered] = BACKGROUND
    return rgb


def _view(h: int, w: int) -> tuple[int, int]:
    """(pooling factor, scale factor) that show an ``h x w`` frame near
    :data:`VIEW` pixels across: frames wider pooled, the rest (pooled or
    not) scaled up by the nearest whole factor."""
    big = max(h, w)
    f = max(1, -(-big // VIEW))
    return f, max(1, round(VIEW / -(-big // f)))


def _scaled(rgb: np.ndarray, s: int) -> np.ndarray:
    return rgb if s == 1 else np.repeat(np.repeat(rgb, s, axis=0), s, axis=1)


#: the least height of a colour bar, so that its five ticks stay apart
_BAR_MIN = 120


def _width(text: str, font) -> int:
    """How far ``text`` runs in ``font`` (the height of a label on its side)."""
    return font.getbbox(text)[2] + 2


def _text_height(font) -> int:
    return font.getbbox("Ag")[3] + 4


def _bar_size(top: float, label: str, font, height: int) -> tuple[int, int]:
    """(width, height) of :func:`_colour_bar` beside a panel ``height`` tall."""
    ticks = max(_width(f"{top * frac:.3g}", font) for frac in (0.0, 0.25, 0.5, 0.75, 1.0))
    return _BAR + 12 + ticks + _text_height(font), max(height, _BAR_MIN, _width(label, font))


def _colour_bar(canvas, x0, y0, height, top, label, font) -> None:
    """A vertical colour bar ``height`` tall from 0 (bottom) to ``top`` at
    ``(x0, y0)``, with ticks and its ``label`` turned on its side."""
    draw = ImageDraw.Draw(canvas)
    ramp = INFERNO[np.round(np.linspace(255, 0, height)).astype(np.intp)]
    canvas.paste(Image.fromarray(np.repeat(ramp[:, None], _BAR, axis=1)), (x0, y0))
    draw.rectangle((x0, y0, x0 + _BAR - 1, y0 + height - 1), outline=_TEXT)
    widest = 0
    for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
        y = y0 + round((height - 1) * (1.0 - frac))
        draw.line((x0 + _BAR, y, x0 + _BAR + 4, y), fill=_TEXT)
        text = f"{top * frac:.3g}"
        box = draw.textbbox((0, 0), text, font=font)
        draw.text((x0 + _BAR + 7, y - (box[3] + box[1]) // 2), text, fill=_TEXT, font=font)
        widest = max(widest, box[2])
    side = Image.new("RGB", (_width(label, font), _text_height(font)), "white")
    ImageDraw.Draw(side).text((0, 0), label, fill=_TEXT, font=font)
    side = side.rotate(90, expand=True)
    canvas.paste(side, (x0 + _BAR + 12 + widest, y0 + max(0, (height - side.height) // 2)))


def _top(values: np.ndarray, least: float) -> float:
    """The colour scale's top: the largest finite value, at least ``least``
    (and above zero)."""
    top = float(np.nanmax(values)) if np.isfinite(values).any() else least
    return top if top > 0 else 1.0


def heatmap_figure(field: np.ndarray, title: str, label: str) -> np.ndarray:
    """A heat map of ``(H, W)`` float64 values (NaN: not covered) from 0 to
    their maximum, with a title and a labelled colour bar: ``(h, w, 3)``
    uint8. Frames wider than :data:`VIEW` are shown as the maximum over
    blocks (the title says so)."""
    h, w = field.shape
    f, s = _view(h, w)
    pooled = pool(field, f, "max")
    top = _top(pooled, 1.0)
    panel = _scaled(colour(pooled, top), s)
    if f > 1:
        title += f" (max over {f}x{f} blocks)"
    big, small = _font(15), _font(12)
    note = f"{w} x {h} pixels, (0, 0) at the top left"
    ph, pw = panel.shape[:2]
    bar_w, bar_h = _bar_size(top, label, small, ph)
    y0 = _PAD // 2 + _text_height(big)
    width = max(3 * _PAD + pw + bar_w, _width(title, big) + 2 * _PAD,
                _width(note, small) + 2 * _PAD)
    canvas = Image.new("RGB", (width, y0 + max(ph + _text_height(small), bar_h) + _PAD),
                       "white")
    draw = ImageDraw.Draw(canvas)
    draw.text((_PAD, _PAD // 2), title, fill=_TEXT, font=big)
    canvas.paste(Image.fromarray(panel), (_PAD, y0))
    draw.text((_PAD, y0 + ph + 3), note, fill=_TEXT, font=small)
    _colour_bar(canvas, 2 * _PAD + pw, y0, max(ph, _BAR_MIN), top, label, small)
    return np.asarray(canvas).copy()


def _as_rgb(img: np.ndarray) -> np.ndarray:
    img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return np.repeat(img[..., None], 3, axis=2) if img.ndim == 2 else img


def compare_figure(shaded: np.ndarray, reference: np.ndarray, covered: np.ndarray,
                   title: str) -> np.ndarray:
    """Side by side: the pipeline's image, the reference's, and their
    difference in 8-bit LSBs as a heat map with its colour bar, under
    ``title``. ``shaded``, ``reference``: ``(H, W)`` or ``(H, W, 3)``
    float64 8-bit images; ``covered``: ``(H, W)`` bool. Returns
    ``(h, w, 3)`` uint8. Frames wider than :data:`VIEW` are pooled: the
    images by their blocks' mean, the difference by its maximum."""
    diff = np.abs(shaded.astype(np.float64) - reference.astype(np.float64))
    if diff.ndim == 3:
        diff = diff.max(axis=2)
    diff = np.where(covered, diff, np.nan)
    h, w = covered.shape
    f, s = _view(h, w)
    pooled = pool(diff, f, "max")
    top = max(1.0, _top(pooled, 1.0))
    panels = [_scaled(_as_rgb(pool(img.astype(np.float64), f, "mean")), s)
              for img in (shaded, reference)]
    panels.append(_scaled(colour(pooled, top), s))
    names = ["pipeline", "reference", "|pipeline - reference|"]
    if f > 1:
        names = [n + f" ({f}x{f} {'max' if i == 2 else 'mean'})" for i, n in enumerate(names)]
    big, small = _font(15), _font(12)
    ph, pw = panels[0].shape[:2]
    slot = max(pw, *(_width(n, small) for n in names))  # a panel's place, its name fits
    label = "8-bit LSBs"
    bar_w, bar_h = _bar_size(top, label, small, ph)
    y0 = _PAD // 2 + 2 * _text_height(big)
    width = max(_PAD + 3 * (slot + _PAD) + bar_w + _PAD, _width(title, big) + 2 * _PAD)
    canvas = Image.new("RGB", (width, y0 + max(ph, bar_h) + _PAD), "white")
    draw = ImageDraw.Draw(canvas)
    draw.text((_PAD, _PAD // 2), title, fill=_TEXT, font=big)
    for i, (panel, name) in enumerate(zip(panels, names, strict=True)):
        x0 = _PAD + i * (slot + _PAD)
        draw.text((x0, y0 - _text_height(small) - 2), name, fill=_TEXT, font=small)
        canvas.paste(Image.fromarray(panel), (x0, y0))
    _colour_bar(canvas, _PAD + 3 * (slot + _PAD), y0, max(ph, _BAR_MIN), top, label, small)
    return np.asarray(canvas).copy()
