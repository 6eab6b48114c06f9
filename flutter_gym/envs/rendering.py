"""Rendering of ``PanelFlutterPullUp-v0``: the deflected panel, the recent deflection
history at the sensor and the sensor phase plane, drawn with matplotlib's Agg backend
(no display needed) into an ``uint8`` (H, W, 3) array; ``"human"`` shows the same frame.

One figure is drawn once; a frame restores that background and draws only the moving
artists onto it (blitting). The axis ranges step through a fixed ladder, so the
background is redrawn only when the deflection leaves the current range.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..kernels.arrays import rgb_channels
from ..kernels.layout import BOOK_CHAOS, BOOK_IMPULSE, BOOK_K

__all__ = ["FrameRenderer", "LaneVideo", "frame_title"]

#: Axis half-ranges of the deflection (w/h) and its rate; the smallest one that holds the data.
_W_LADDER = (1.2, 2.5, 5.0, 10.0, 1e3, 1e6)
_RATE_LADDER = (20.0, 40.0, 80.0, 160.0, 1e4, 1e7)


def _rung(ladder: tuple[float, ...], value: float) -> float:
    for v in ladder:
        if value <= v:
            return v
    return ladder[-1]


def frame_title(control_interval: float, required_turn: float, book: np.ndarray, nload: float) -> str:
    """The frame's title line from the bookkeeping row ``(k, impulse, chaos, ncmd_prev)``."""
    return (
        f"tau = {book[BOOK_K] * control_interval:5.1f}   n = {float(nload):4.2f}   "
        f"turn {100.0 * book[BOOK_IMPULSE] / required_turn:5.1f} %   lambda_hat = {book[BOOK_CHAOS]:+.2f}"
    )


class _MonoText:
    """A line of monospaced text stamped into an RGB frame from glyphs rendered once
    (matplotlib's FreeType font, DejaVu Sans Mono): a fraction of a millisecond instead of
    a text layout and rasterisation per frame."""

    _CHARS = "".join(chr(c) for c in range(32, 127))

    def __init__(self, size_pt: float, dpi: float) -> None:
        from matplotlib import font_manager
        from matplotlib.ft2font import FT2Font

        font = FT2Font(font_manager.findfont(font_manager.FontProperties(family="monospace")))
        font.set_size(size_pt, dpi)
        font.set_text(self._CHARS, 0.0)
        font.draw_glyphs_to_bitmap(antialiased=True)
        strip = np.asarray(font.get_image(), dtype=np.float32) / 255.0
        self.advance = font.get_width_height()[0] / 64.0 / len(self._CHARS)
        self.height = strip.shape[0]
        self.cell = int(np.ceil(self.advance))
        pad = np.zeros((self.height, self.cell * (len(self._CHARS) + 1)), dtype=np.float32)
        pad[:, : strip.shape[1]] = strip
        #: (characters, height, cell) alpha of each glyph, in order of ``_CHARS``
        self.table = np.stack(
            [
                pad[:, int(round(i * self.advance)) : int(round(i * self.advance)) + self.cell]
                for i in range(len(self._CHARS))
            ]
        )

    def stamp(self, rgb: np.ndarray, text: str, top: int, center: int) -> None:
        """Draw ``text`` in black onto ``rgb`` (H, W, 3) uint8, centred at column ``center``."""
        codes = np.frombuffer(text.encode("ascii", "replace"), dtype=np.uint8).astype(np.int64) - 32
        codes[(codes < 0) | (codes >= len(self._CHARS))] = self._CHARS.index("?")
        n = codes.size
        x0 = np.rint(np.arange(n) * self.advance).astype(np.int64)
        alpha = np.zeros((self.height, int(x0[-1]) + self.cell if n else 1), dtype=np.float32)
        span = np.arange(self.cell)
        for parity in (0, 1):  # neighbours' cells overlap by a pixel: even and odd characters apart
            cols = (x0[parity::2, None] + span).ravel()
            glyphs = self.table[codes[parity::2]].transpose(1, 0, 2).reshape(self.height, -1)
            alpha[:, cols] = np.maximum(alpha[:, cols], glyphs)
        left = int(round(center - 0.5 * n * self.advance))
        lo, hi = max(0, left), min(rgb.shape[1], left + alpha.shape[1])
        if hi <= lo:
            return
        region = rgb[top : top + self.height, lo:hi]
        a = alpha[: region.shape[0], lo - left : hi - left, None]
        region[...] = (region * (1.0 - a)).astype(np.uint8)


class FrameRenderer:
    """Reusable matplotlib figure: a static background and blitted moving artists."""

    def __init__(self, n_modes: int, sensor_z: float, history: float, width: int = 960, height: int = 360) -> None:
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
        except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
            raise ImportError("rendering needs matplotlib: pip install matplotlib") from exc
        self.n = n_modes
        self.z = np.linspace(0.0, 1.0, 101)
        self.phi = np.sin(np.multiply.outer(self.z, np.arange(1, n_modes + 1)) * np.pi)
        self.phi_s = np.sin(np.arange(1, n_modes + 1) * np.pi * sensor_z)
        self.history = history
        dpi = 100
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.axes = ax1, ax2, ax3 = self.fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.2, 1.4, 1.0]})
        self.fig.subplots_adjust(left=0.075, right=0.985, bottom=0.15, top=0.84, wspace=0.32)
        (self.shape_line,) = ax1.plot(self.z, np.zeros_like(self.z), "C0-", lw=2.5, animated=True)
        ax1.axhline(0.0, color="0.6", lw=0.8)
        (self.sensor_dot,) = ax1.plot([sensor_z], [0.0], "C3o", animated=True)
        ax1.set(xlim=(0, 1), ylim=(-1.5, 1.5), xlabel="z / a", ylabel="w / h", title="panel shape")
        (self.hist_line,) = ax2.plot([], [], "C0-", lw=1.2, animated=True)
        ax2.set(xlim=(-history, 0.0), xlabel="tau - now", ylabel="w / h at sensor", title="deflection history")
        (self.phase_line,) = ax3.plot([], [], "C2-", lw=0.8, animated=True)
        (self.phase_dot,) = ax3.plot([], [], "C3o", ms=4, animated=True)
        ax3.set(xlabel="w / h", ylabel="dw/dtau / h", title="phase plane")
        self.text = _MonoText(11.0, dpi)
        self._moving = (
            (ax1, self.shape_line),
            (ax1, self.sensor_dot),
            (ax2, self.hist_line),
            (ax3, self.phase_line),
            (ax3, self.phase_dot),
        )
        self._limits: tuple[float, float] | None = None
        self._background: Any = None

    def _set_limits(self, wlim: float, dlim: float) -> None:
        """Axis ranges; a change redraws the static background."""
        if self._limits == (wlim, dlim) and self._background is not None:
            return
        _, ax2, ax3 = self.axes
        ax2.set_ylim(-wlim, wlim)
        ax3.set_xlim(-wlim, wlim)
        ax3.set_ylim(-dlim, dlim)
        self.canvas.draw()
        self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self._limits = (wlim, dlim)

    def frame(self, x: np.ndarray, hist: np.ndarray, spacing: float, title: str) -> np.ndarray:
        """RGB frame for state x (2N,) and sensor history hist (T, 2) = (w, w') every spacing."""
        self.shape_line.set_ydata(self.phi @ x[: self.n])
        self.sensor_dot.set_ydata([float(self.phi_s @ x[: self.n])])
        m = hist.shape[0]
        wlim, dlim = _W_LADDER[0], _RATE_LADDER[0]
        if m:
            t = (np.arange(m) - (m - 1)) * spacing
            self.hist_line.set_data(t, hist[:, 0])
            self.phase_line.set_data(hist[:, 0], hist[:, 1])
            self.phase_dot.set_data(hist[-1:, 0], hist[-1:, 1])
            wlim = _rung(_W_LADDER, 1.05 * float(np.max(np.abs(hist[:, 0]))))
            dlim = _rung(_RATE_LADDER, 1.05 * float(np.max(np.abs(hist[:, 1]))))
        else:
            for line in (self.hist_line, self.phase_line, self.phase_dot):
                line.set_data([], [])
        self._set_limits(wlim, dlim)
        self.canvas.restore_region(self._background)
        for ax, artist in self._moving:
            ax.draw_artist(artist)
        rgb = rgb_channels(np.asarray(self.canvas.buffer_rgba()))
        self.text.stamp(rgb, title, top=int(0.04 * rgb.shape[0]), center=rgb.shape[1] // 2)
        return rgb

    def close(self) -> None:
        self.fig.clear()
        self._background = None


class LaneVideo:
    """Frames of the first ``lanes`` lanes of a batch core (the vector env draws every
    lane, the SB3 adapter lane 0): their sensor histories over ``cfg.history`` and one
    lazily built :class:`FrameRenderer`."""

    def __init__(self, cfg: Any, record_spacing: float, rec_every: int, lanes: int = 1) -> None:
        self.cfg = cfg
        self.hist = np.zeros((lanes, max(1, int(round(cfg.history / record_spacing))), 2))
        self.length = np.zeros(lanes, dtype=np.int64)
        self.spacing = rec_every * cfg.dt
        self.renderer: FrameRenderer | None = None

    def clear(self, lanes: Any = slice(None)) -> None:
        """Start a new episode's history in ``lanes`` (index, mask or slice; default all)."""
        self.length[lanes] = 0

    def record(self, rec: np.ndarray) -> None:
        """Append one step's sensor records (lanes, R, 2) (a longer batch: its first lanes)."""
        h = self.hist
        rec = rec[: h.shape[0]]
        m = rec.shape[1]
        if m >= h.shape[1]:
            h[:] = rec[:, -h.shape[1] :]
        else:
            h[:, :-m] = h[:, m:]
            h[:, -m:] = rec
        np.minimum(self.length + m, h.shape[1], out=self.length)

    def tail(self, i: int = 0) -> np.ndarray:
        """Lane i's recorded history (T, 2), a copy."""
        return self.hist[i, self.hist.shape[1] - self.length[i] :].copy()

    def set_tail(self, i: int, tail: np.ndarray | None) -> None:
        """Replace lane i's history by ``tail`` (T, 2) (None: empty)."""
        self.length[i] = 0
        if tail is not None:
            tail = np.asarray(tail)[-self.hist.shape[1] :]
            self.hist[i, self.hist.shape[1] - tail.shape[0] :] = tail
            self.length[i] = tail.shape[0]

    def frame(self, i: int, x: np.ndarray, nload: float, book: np.ndarray) -> np.ndarray:
        """Lane i's RGB frame: state x, bookkeeping row ``book``, load factor ``nload``."""
        cfg = self.cfg
        if self.renderer is None:
            self.renderer = FrameRenderer(cfg.params.n_modes, cfg.params.sensor_z, cfg.history)
        title = frame_title(cfg.control_interval, cfg.required_turn, book, nload)
        return self.renderer.frame(x, self.hist[i, self.hist.shape[1] - self.length[i] :], self.spacing, title)

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["renderer"] = None  # a matplotlib figure: rebuilt on the next frame
        return state
