"""Rendering of ``PanelFlutterPullUp-v0``: the deflected panel, the recent deflection
history at the sensor and the sensor phase plane, drawn with matplotlib's Agg backend
(no display needed) into an ``uint8`` (H, W, 3) array; ``"human"`` shows the same frame.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FrameRenderer"]


class FrameRenderer:
    """Reusable matplotlib figure (artists updated in place, ~ms per frame)."""

    def __init__(self, n_modes: int, sensor_z: float, history: float, width: int = 960, height: int = 360) -> None:
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
        except ImportError as exc:  # pragma: no cover - matplotlib is a dependency of the extra
            raise ImportError("rendering needs matplotlib: pip install 'flutter_gym[render]'") from exc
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
        (self.shape_line,) = ax1.plot(self.z, np.zeros_like(self.z), "C0-", lw=2.5)
        ax1.axhline(0.0, color="0.6", lw=0.8)
        (self.sensor_dot,) = ax1.plot([sensor_z], [0.0], "C3o")
        ax1.set(xlim=(0, 1), ylim=(-1.5, 1.5), xlabel="z / a", ylabel="w / h", title="panel shape")
        (self.hist_line,) = ax2.plot([], [], "C0-", lw=1.2)
        ax2.set(xlim=(-history, 0.0), ylim=(-1.2, 1.2), xlabel="tau - now", ylabel="w / h at sensor",
                title="deflection history")
        (self.phase_line,) = ax3.plot([], [], "C2-", lw=0.8)
        (self.phase_dot,) = ax3.plot([], [], "C3o", ms=4)
        ax3.set(xlim=(-1.2, 1.2), ylim=(-20, 20), xlabel="w / h", ylabel="dw/dtau / h", title="phase plane")
        self.title = self.fig.suptitle("")

    def frame(self, x: np.ndarray, hist: np.ndarray, spacing: float, title: str) -> np.ndarray:
        """RGB frame for state x (2N,) and sensor history hist (T, 2) = (w, w') every spacing."""
        self.shape_line.set_ydata(self.phi @ x[: self.n])
        self.sensor_dot.set_ydata([float(self.phi_s @ x[: self.n])])
        m = hist.shape[0]
        if m:
            t = (np.arange(m) - (m - 1)) * spacing
            self.hist_line.set_data(t, hist[:, 0])
            self.phase_line.set_data(hist[:, 0], hist[:, 1])
            self.phase_dot.set_data(hist[-1:, 0], hist[-1:, 1])
            wlim = max(1.2, 1.1 * float(np.max(np.abs(hist[:, 0]))))
            dlim = max(20.0, 1.1 * float(np.max(np.abs(hist[:, 1]))))
            _, ax2, ax3 = self.axes
            ax2.set_ylim(-wlim, wlim)
            ax3.set_xlim(-wlim, wlim)
            ax3.set_ylim(-dlim, dlim)
        self.title.set_text(title)
        self.canvas.draw()
        buf = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(buf[:, :, :3], dtype=np.uint8)

    def close(self) -> None:
        self.fig.clear()
