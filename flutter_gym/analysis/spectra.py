"""Power spectra of recorded responses (``scipy.signal.welch``) and dominant frequencies."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks, welch

from ..simulate import Trajectory
from ..validation import InputError

__all__ = ["PowerSpectrum", "power_spectrum"]


@dataclass(frozen=True, eq=False)
class PowerSpectrum:
    """Welch estimate of the sensor deflection's spectrum.

    Attributes:
        freq: frequencies in cycles per unit ``tau``, (F,).
        psd: power spectral density of ``w/h``, (F,).
        dominant: frequencies of the largest spectral peaks, strongest first (<= n_dominant).
        dominant_power: their PSD values.
    """

    freq: np.ndarray
    psd: np.ndarray
    dominant: np.ndarray
    dominant_power: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies ``2 pi freq``."""
        return 2.0 * np.pi * self.freq


def power_spectrum(
    traj: Trajectory,
    t_min: float | None = None,
    nperseg: int | None = None,
    n_dominant: int = 5,
    rel_height: float = 1e-3,
    signal: str = "w",
) -> PowerSpectrum:
    """Welch power spectrum of ``traj.w`` (or ``"a1"``..) after ``t_min``, mean removed.

    Args:
        traj: a single, uniformly recorded trajectory.
        t_min: discard records before this time (the transient).
        nperseg: Welch segment length in samples (default: 1/8 of the record, >= 256).
        n_dominant: how many dominant peaks to report.
        rel_height: peaks below ``rel_height * max(psd)`` are ignored.
        signal: "w" (sensor deflection) or "a<r>" (a modal amplitude).
    """
    if not isinstance(traj, Trajectory) or traj.batched:
        raise InputError("power_spectrum: traj must be a single (unbatched) Trajectory")
    sel = np.ones(traj.t.size, bool) if t_min is None else traj.t >= t_min
    if signal == "w":
        y = traj.w[sel]
    elif signal.startswith("a") and signal[1:].isdigit() and 1 <= int(signal[1:]) <= traj.a.shape[1]:
        y = traj.a[sel, int(signal[1:]) - 1]
    else:
        raise InputError(f"power_spectrum: signal must be 'w' or 'a1'..'a{traj.a.shape[1]}', got {signal!r}")
    if y.size < 16 or not np.all(np.isfinite(y)):
        raise InputError(f"power_spectrum: need >= 16 finite samples after t_min, got {y.size}")
    dt = float(np.mean(np.diff(traj.t)))
    if nperseg is None:
        nperseg = int(min(y.size, max(256, y.size // 8)))
    freq, psd = welch(y, fs=1.0 / dt, nperseg=nperseg, detrend="constant", scaling="density")
    idx, _ = find_peaks(psd, height=rel_height * float(psd.max()) if psd.max() > 0 else None)
    idx = idx[np.argsort(psd[idx])[::-1][:n_dominant]]
    return PowerSpectrum(freq, psd, freq[idx], psd[idx])
