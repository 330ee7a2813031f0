"""Figures of a rolling.nc: force and resistance against time, the force spectrum (narrow band and
1/3-octave bands), contact force maps in the wheel frame at a few times, an animation of the
moving patch (GIF, matplotlib's PillowWriter), and the resistance coefficient against speed of
a speed sweep (:func:`plot_coefficient_curve`)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.animation as animation  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from tyreroad.contact.solver.rolling_io import force_psd, third_octave_levels  # noqa: E402
from tyreroad.pipeline.plots import save  # noqa: E402

MS, MM, UM = 1e3, 1e3, 1e6


def plot_time_series(ds: xr.Dataset, out_dir: Path) -> list[Path]:
    t = ds["time"].values * MS
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    axes[0].plot(t, ds["total_force"].values, lw=0.8)
    axes[0].set_ylabel("total force [N]")
    axes[1].plot(t, ds["resistance_force"].values, lw=0.8, color="C1")
    axes[1].set_ylabel("resistance [N]")
    axes[2].plot(t, ds["approach"].values * UM, lw=0.8, color="C2")
    axes[2].set_ylabel("approach [um]")
    axes[2].set_xlabel("time [ms]")
    steady = float(ds.attrs.get("steady_state_time", 0.0)) * MS
    for ax in axes:
        ax.axvline(steady, color="k", lw=0.6, ls=":")
    mu = ds.attrs.get("rolling_resistance_coefficient", np.nan)
    axes[0].set_title(
        f"Rolling at {ds.attrs['speed']:g} m/s: resistance coefficient {mu:.4g} "
        f"(steady from {steady:.3g} ms, dotted)"
    )
    return save(fig, out_dir, "rolling_time")


def plot_spectrum(ds: xr.Dataset, out_dir: Path) -> list[Path]:
    steady = float(ds.attrs.get("steady_state_time", 0.0))
    part = ds["time"].values >= steady
    dt = float(ds.attrs["time_step"])
    force = ds["total_force"].values[part]
    if force.size < 16:
        force = ds["total_force"].values
    f, p = force_psd(force, dt)
    centres, levels = third_octave_levels(f, p)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6))
    ax1.semilogy(f[1:], np.maximum(p[1:], 1e-300), lw=0.8)
    ax1.set_xlabel("frequency [Hz]")
    ax1.set_ylabel("force PSD [N^2/Hz]")
    ax1.set_title("Contact force spectrum (steady part, mean removed)")
    if centres.size:
        ax2.bar(np.arange(centres.size), np.where(np.isfinite(levels), levels, np.nan))
        ax2.set_xticks(np.arange(centres.size))
        ax2.set_xticklabels([f"{c:.0f}" for c in centres], rotation=90, fontsize=7)
    ax2.set_xlabel("1/3-octave band centre [Hz]")
    ax2.set_ylabel("level [dB re 1 N]")
    return save(fig, out_dir, "rolling_spectrum")


def _map_extent(ds: xr.Dataset) -> list[float]:
    x = ds["x"].values * MM
    y = ds["y"].values * MM
    dx = (x[1] - x[0]) if x.size > 1 else 1.0
    dy = (y[1] - y[0]) if y.size > 1 else 1.0
    return [x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2]


def plot_force_maps(ds: xr.Dataset, out_dir: Path, count: int = 4) -> list[Path]:
    frames = ds.sizes.get("frame", 0)
    if frames == 0:
        return []
    picks = np.unique(np.linspace(0, frames - 1, min(count, frames)).astype(int))
    vmax = float(ds["element_force"].max()) or 1.0
    fig, axes = plt.subplots(1, picks.size, figsize=(3.2 * picks.size, 3), squeeze=False)
    for ax, i in zip(axes[0], picks, strict=True):
        im = ax.imshow(
            ds["element_force"].values[i],
            origin="lower",
            extent=_map_extent(ds),
            vmin=0,
            vmax=vmax,
            cmap="viridis",
            aspect="equal",
        )
        ax.set_title(f"t = {ds['frame_time'].values[i] * MS:.3g} ms", fontsize=8)
        ax.set_xlabel("x, wheel frame [mm]")
    axes[0][0].set_ylabel("y [mm]")
    fig.colorbar(im, ax=axes[0].tolist(), label="element force [N]")
    return save(fig, out_dir, "rolling_force_maps")


def animate_patch(ds: xr.Dataset, out_dir: Path, max_frames: int = 60) -> list[Path]:
    """GIF of the contact patch in the wheel frame (PillowWriter)."""
    frames = ds.sizes.get("frame", 0)
    if frames < 2:
        return []
    idx = np.unique(np.linspace(0, frames - 1, min(max_frames, frames)).astype(int))
    vmax = float(ds["element_force"].max()) or 1.0
    fig, ax = plt.subplots(figsize=(4, 3))
    im = ax.imshow(
        ds["element_force"].values[idx[0]],
        origin="lower",
        extent=_map_extent(ds),
        vmin=0,
        vmax=vmax,
        cmap="viridis",
    )
    title = ax.set_title("")
    ax.set_xlabel("x, wheel frame [mm]")
    ax.set_ylabel("y [mm]")

    def update(k):
        im.set_data(ds["element_force"].values[idx[k]])
        title.set_text(f"t = {ds['frame_time'].values[idx[k]] * MS:.3g} ms")
        return (im, title)

    anim = animation.FuncAnimation(fig, update, frames=idx.size, blit=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "rolling_patch.gif"
    # Pillow picks the format from the extension: write a .gif beside the target, then rename
    # (atomic on one file system, as tyreroad.ncio.atomic_output does for the other outputs)
    partial = out_dir / f".{path.stem}.{os.getpid()}.partial.gif"
    try:
        anim.save(str(partial), writer=animation.PillowWriter(fps=12))
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
        plt.close(fig)
    return [path]


def plot_coefficient_curve(
    speeds: np.ndarray,
    coefficients: np.ndarray,
    out_dir: Path,
    label: str = "",
    tau_over_a: float | None = None,
) -> list[Path]:
    """Resistance coefficient against speed (and against v tau / a if ``tau_over_a`` [s m-1])."""
    fig, ax = plt.subplots(figsize=(6, 4))
    x = speeds if tau_over_a is None else speeds * tau_over_a
    ax.semilogx(x, coefficients, "o-", ms=3, label=label or None)
    ax.set_xlabel("speed [m/s]" if tau_over_a is None else "v tau / a")
    ax.set_ylabel("rolling resistance coefficient")
    if label:
        ax.legend()
    return save(fig, out_dir, "rolling_coefficient")


def plot_rolling(ds: xr.Dataset, out_dir: Path) -> list[Path]:
    """All figures of a rolling.nc."""
    out_dir = Path(out_dir)
    return (
        plot_time_series(ds, out_dir)
        + plot_spectrum(ds, out_dir)
        + plot_force_maps(ds, out_dir)
        + animate_patch(ds, out_dir)
    )
