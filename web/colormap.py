"""The fringe colour scale of every contour the viewer draws, and its legend.

Blue (low) to red (high), as structural post-processors show displacement and strain-energy
fringes; the scale is Google's "Turbo" (Mikhailov 2019), evaluated from its published polynomial
fit, which keeps perceived lightness smooth, so equal steps in value look like equal steps. Only
its 0.1–0.9 stretch is used: Turbo's ends are near-black violet and maroon, which on a shaded
surface read as shadow rather than as "lowest" and "highest".

``ColorBar`` is one fringe plot's scale: its HTML (beside the plot in its panel, and over the 3-D
view) and ``stamp``, the same bar drawn into an exported PNG.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np

# Turbo's polynomial approximation, coefficients of t⁰…t⁵ per channel (A. Mikhailov, 2019).
_TURBO = np.array(
    [
        [0.13572138, 4.61539260, -42.66032258, 132.13108234, -152.94239396, 59.28637943],
        [0.09140261, 2.19418839, 4.84296658, -14.18503333, 4.27729857, 2.82956604],
        [0.10667330, 12.64194608, -60.58204836, 110.36276771, -89.90310912, 27.34824973],
    ]
)


SPAN = (0.1, 0.9)


def colors(values: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """(n, 3) uint8 RGB of ``values`` on [vmin, vmax] (clipped; a zero range maps to the low end)."""
    v = np.asarray(values, dtype=float)
    span = vmax - vmin
    t = np.clip((v - vmin) / span, 0.0, 1.0) if span > 0 else np.zeros_like(v)
    t = SPAN[0] + (SPAN[1] - SPAN[0]) * np.nan_to_num(t)
    powers = t[..., None] ** np.arange(6)
    rgb = np.clip(powers @ _TURBO.T, 0.0, 1.0)
    return np.round(255 * rgb).astype(np.uint8)


def legend_html(title: str, vmin: float, vmax: float, unit: str = "", *, ticks: int = 5) -> str:
    """A horizontal colour bar with ``ticks`` labelled values, for a GUI HTML element."""
    stops = colors(np.linspace(0, 1, 16), 0.0, 1.0)
    gradient = ", ".join(f"rgb({r},{g},{b}) {100 * i / 15:.1f}%" for i, (r, g, b) in enumerate(stops))
    labels = "".join(
        f'<span style="flex:1;text-align:{"left" if i == 0 else "right" if i == ticks - 1 else "center"}">'
        f"{_number(vmin + (vmax - vmin) * i / (ticks - 1))}</span>"
        for i in range(ticks)
    )
    unit_text = f" [{html.escape(unit)}]" if unit else ""
    return (
        '<div style="font-size:0.8em;padding:2px 0">'
        f"<div><b>{html.escape(title)}</b>{unit_text}</div>"
        f'<div style="height:12px;border-radius:2px;background:linear-gradient(to right, {gradient})"></div>'
        f'<div style="display:flex">{labels}</div></div>'
    )


def _number(x: float) -> str:
    text = f"{x:.3g}"
    return "0" if float(text) == 0 else text  # no "-0"


@dataclass(frozen=True)
class ColorBar:
    """A fringe plot's colour scale: what it shows, its range and unit, and a line of notes."""

    title: str
    vmin: float
    vmax: float
    unit: str = ""
    note: str = ""
    ticks: int = 5

    def labels(self) -> list[str]:
        return [_number(self.vmin + (self.vmax - self.vmin) * i / (self.ticks - 1)) for i in range(self.ticks)]

    def html(self) -> str:
        note = f'<div style="font-size:0.75em">{html.escape(self.note)}</div>' if self.note else ""
        return legend_html(self.title, self.vmin, self.vmax, self.unit, ticks=self.ticks) + note


def stamp(image, bar: ColorBar, *, width: int = 360):
    """``image`` (PIL) with ``bar`` drawn in its lower left corner, on a white box: title and unit,
    the colour ramp, its tick labels and the note — what the viewer shows over the 3-D view."""
    from PIL import Image, ImageDraw

    image = image.convert("RGB")
    width = min(width, image.width - 20)
    font, small = _font(13), _font(11)
    title = _wrap(bar.title + (f" [{bar.unit}]" if bar.unit else ""), font, width - 12)
    note_lines = _wrap(bar.note, small, width - 12) if bar.note else []
    top = 6 + 17 * len(title)  # the ramp's top
    height = top + 14 + 4 + 15 + 14 * len(note_lines) + 6
    box = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(box)
    draw.rectangle((0, 0, width - 1, height - 1), outline=(190, 190, 190))
    for k, line in enumerate(title):
        draw.text((6, 5 + 17 * k), line, fill=(20, 20, 20), font=font)
    ramp = colors(np.linspace(0.0, 1.0, width - 12), 0.0, 1.0)
    box.paste(Image.fromarray(np.repeat(ramp[None], 14, axis=0)), (6, top))
    labels = bar.labels()
    for i, text in enumerate(labels):
        w = draw.textlength(text, font=small)
        x = 6 + (width - 12) * i / (len(labels) - 1)
        x = min(max(x - w / 2, 6), width - 6 - w)
        draw.text((x, top + 17), text, fill=(20, 20, 20), font=small)
    for k, line in enumerate(note_lines):
        draw.text((6, top + 33 + 14 * k), line, fill=(60, 60, 60), font=small)
    image.paste(box, (10, image.height - height - 10))
    return image


FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"  # Debian's fonts-dejavu-core (has ³, ≥, ·)


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.truetype(FONT, size)
    except OSError:  # no DejaVu: Pillow's own font (lacks a few signs)
        return ImageFont.load_default(size=size)


def _wrap(text: str, font, width: int) -> list[str]:
    from PIL import Image, ImageDraw

    draw = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    lines, line = [], ""
    for word in text.split():
        trial = f"{line} {word}".strip()
        if line and draw.textlength(trial, font=font) > width:
            lines.append(line)
            line = word
        else:
            line = trial
    return lines + ([line] if line else [])
