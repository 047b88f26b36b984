"""Text on RGB frames: monospaced text rasterised by FreeType (through matplotlib, no GUI, no
figure) and blended into uint8 images with numpy. Used by the video overlay."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

__all__ = ["TextPainter"]


@lru_cache(maxsize=1)
def _font_path() -> str:
    from matplotlib import font_manager

    return font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans Mono"))


class TextPainter:
    """Monospaced text blended into RGB uint8 images (FreeType through matplotlib; no GUI)."""

    def __init__(self, size_px: int) -> None:
        from matplotlib.ft2font import FT2Font

        self.size = max(6, int(size_px))
        self._font = FT2Font(_font_path())
        self.line_height = round(self.size * 1.25)
        self._ascent = round(self.size * 0.95)
        self._cache: dict[str, tuple[np.ndarray, int]] = {}

    def bitmap(self, text: str) -> tuple[np.ndarray, int]:
        """(alpha (h, w) in [0, 1], row of the top of the bitmap inside a line box)."""
        if text not in self._cache:
            if len(self._cache) > 4096:
                self._cache.clear()
            font = self._font
            font.clear()
            font.set_size(self.size, 72)  # points at 72 dpi = pixels
            font.set_text(text, 0.0)
            font.draw_glyphs_to_bitmap(antialiased=True)
            alpha = np.asarray(font.get_image(), dtype=np.float32) / 255.0
            descent = round(font.get_descent() / 64)
            self._cache[text] = (alpha, self._ascent - (alpha.shape[0] - descent))
        return self._cache[text]

    def width(self, text: str) -> int:
        return self.bitmap(text)[0].shape[1]

    def draw(
        self, image: np.ndarray, text: str, x: int, y: int, colour: Sequence[float] = (1.0, 1.0, 1.0)
    ) -> None:
        """Blend ``text`` with its line box's top-left corner at pixel (x, y), clipped to the image."""
        alpha, top = self.bitmap(text)
        _blend(image, alpha, x, y + top, np.asarray(colour, dtype=np.float32) * 255.0)

    def box(self, image: np.ndarray, x: int, y: int, w: int, h: int, opacity: float = 0.55) -> None:
        """Darken a rectangle (the text's background)."""
        _blend(image, np.full((h, w), opacity, dtype=np.float32), x, y, np.zeros(3, dtype=np.float32))

    def block(
        self,
        image: np.ndarray,
        lines: Sequence[str],
        x: int,
        y: int,
        colours: Sequence[Sequence[float]] | None = None,
    ) -> tuple[int, int, int, int]:
        """Lines of text on one dark box, top-left at (x, y); returns the box (x0, y0, x1, y1)."""
        if not lines:
            return (x, y, x, y)
        pad = max(2, self.size // 4)
        w = max(self.width(line) for line in lines) + 2 * pad
        h = self.line_height * len(lines) + 2 * pad
        self.box(image, x, y, w, h)
        for k, line in enumerate(lines):
            colour = colours[k] if colours else (1.0, 1.0, 1.0)
            self.draw(image, line, x + pad, y + pad + k * self.line_height, colour)
        return (x, y, x + w, y + h)


def _blend(image: np.ndarray, alpha: np.ndarray, x: int, y: int, colour: np.ndarray) -> None:
    h, w = alpha.shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, image.shape[1]), min(y + h, image.shape[0])
    if x0 >= x1 or y0 >= y1:
        return
    a = alpha[y0 - y : y1 - y, x0 - x : x1 - x, None]
    region = image[y0:y1, x0:x1].astype(np.float32)
    image[y0:y1, x0:x1] = (region * (1.0 - a) + colour * a + 0.5).astype(np.uint8)
