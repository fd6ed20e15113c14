"""Figures 2-8 of the paper (matplotlib, headless): each as vector PDF and 200-dpi PNG, one style,
mathtext labels with SI units."""

from __future__ import annotations

from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import SymLogNorm
from matplotlib.ticker import MaxNLocator

from ..core.stability import VERDICTS
from ..core.sweep import StabilityMap
from ..output import atomic_output
from .studies import ConvergenceStudy, GrowthStudy, SpectrumStudy

#: Raster resolution of the PNG copies.
PNG_DPI = 200
#: One style for every figure: serif text with Computer Modern mathtext, thin grid, inward ticks.
STYLE = {
    "font.family": "serif",
    "font.size": 9,
    "mathtext.fontset": "cm",
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "legend.frameon": False,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "axes.grid": True,
    "grid.alpha": 0.25,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.0,
    "savefig.bbox": "tight",
}
#: Axis labels shared by Figs. 4 and 5.
INV_PI_L = r"$\Pi_l^{-1} = l_0 / R_B$"
PI_M_PI_L = r"$\Pi_M \Pi_l = m R_B / M$"


def _styled(plot: Callable[..., Any]) -> Callable[..., Path]:
    """Run a plotting function under STYLE; it returns the figure, saved as PDF beside the PNG path."""

    @wraps(plot)
    def run(*args: Any, **kwargs: Any) -> Path:
        *data, path = args
        with plt.rc_context(STYLE):
            fig = plot(*data, **kwargs)
            return _save(fig, Path(path))

    return run


def _save(fig: plt.Figure, path: Path) -> Path:
    """path as a PNG at PNG_DPI, then the same name as vector PDF, each written whole or not at all
    (OutputError); returns the PNG path."""
    try:
        for suffix, options in ((".png", {"dpi": PNG_DPI}), (".pdf", {})):
            with atomic_output(path.with_suffix(suffix)) as stream:
                fig.savefig(stream, format=suffix[1:], **options)
    finally:
        plt.close(fig)
    return path.with_suffix(".png")


@_styled
def plot_fig2(equilibria: dict) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(3.4, 4.2), layout="constrained")
    for label, eq in equilibria.items():
        ax.plot(eq.y, eq.x, "--" if "no aero" in label else "-", label=label.replace("M = ", "$M$ = "))
    ax.invert_yaxis()
    ax.set_xlabel(r"$y / l_0$ (behind the local vertical)")
    ax.set_ylabel(r"$x / l_0$ (down the local vertical)")
    ax.set_title(r"Fig. 2: equilibria, $l_0 = 80$ km")
    ax.legend(title="(without aerodynamics both hang vertically)", title_fontsize=7)
    return fig


@_styled
def plot_fig3(study: ConvergenceStudy) -> plt.Figure:
    labels = list(study.eigenvalues)
    fig, axes = plt.subplots(1, len(labels), figsize=(2.6 * len(labels), 2.8), sharey=True, layout="constrained")
    w = study.orbit_rate_rad_s
    for ax, label in zip(np.atleast_1d(axes), labels, strict=True):
        values = study.eigenvalues[label]
        for k in range(values.shape[1]):
            ax.plot(study.nodes, values[:, k].real * w * 1e6, "o-", ms=2.5, label=f"mode {k + 1}")
        ax.set_xlabel(r"nodes $N$")
        ax.set_title(label)
    np.atleast_1d(axes)[0].set_ylabel(r"real part $n$ [$10^{-6}$ s$^{-1}$]")
    fig.legend(*np.atleast_1d(axes)[0].get_legend_handles_labels(), loc="outside lower center", ncols=5)
    fig.suptitle(r"Fig. 3: real parts of the first five modes versus $N$ ($l_0 = 80$ km, $M = 1000$ kg)", size=9)
    return fig


def _linear_threshold(values: np.ndarray, decades: float = 3.0) -> float:
    """The symmetric-log scales are linear within +-(largest |n|) 10^-decades."""
    return float(np.nanmax(np.abs(values))) * 10.0**-decades


def _symlog_ticks(threshold: float, limit: float) -> list[float]:
    """0 and +-10^k from ten times the linear threshold up to the limit (no labels crowding zero)."""
    decades = 10.0 ** np.arange(np.ceil(np.log10(10 * threshold)), np.floor(np.log10(limit)) + 1)
    return sorted([*(-decades), 0.0, *decades])


def _math(label: str) -> str:
    """Model-variant labels with their symbols in mathtext."""
    for symbol in ("C_d", "C_D", "m = 0"):
        label = label.replace(symbol, f"${symbol}$")
    return label


@_styled
def plot_fig4(result: StabilityMap) -> plt.Figure:
    """Fig. 4 as a map: symmetric-log colours (growing red, decaying blue), the n = 0 line in black."""
    fig, ax = plt.subplots(figsize=(4.2, 3.4), layout="constrained")
    n = result.first_real_1_s
    limit = float(np.nanmax(np.abs(n)))
    threshold = _linear_threshold(n, decades=4.0)  # the decaying side is two decades below the growing one
    norm = SymLogNorm(linthresh=threshold, vmin=-limit, vmax=limit, base=10)
    x, y = np.meshgrid(result.inverse_pi_l, result.pi_m_pi_l, indexing="ij")
    mesh = ax.pcolormesh(x, y, n, norm=norm, cmap="RdBu_r", shading="nearest", rasterized=True)
    if np.nanmin(n) < 0 < np.nanmax(n):
        ax.contour(x, y, n, levels=[0.0], colors="k", linewidths=1.2)
        ax.plot([], [], "k-", label=r"$n = 0$")
        ax.legend(loc="upper left")
    _mark_unresolved(ax, x, y, result.verdict)
    bar = fig.colorbar(mesh, ax=ax, ticks=_symlog_ticks(threshold, limit))
    bar.set_label(r"real part of the first eigenvalue $n$ [s$^{-1}$]")
    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.set_xlabel(INV_PI_L)
    ax.set_ylabel(PI_M_PI_L)
    ax.set_title(r"Fig. 4: $n$ of the first mode (symmetric-log colours)")
    ax.grid(False)
    return fig


@_styled
def plot_fig5(result: StabilityMap) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(4.2, 3.4), layout="constrained")
    x, y = np.meshgrid(result.inverse_pi_l, result.pi_m_pi_l, indexing="ij")
    n = result.first_real_1_s
    levels = _signed_decades(n)  # sign-separated: decaying dashed blue, growing solid red
    colours = ["tab:blue" if v < 0 else "tab:red" for v in levels]
    styles = ["--" if v < 0 else "-" for v in levels]
    contour = ax.contour(x, y, n, levels=levels, colors=colours, linestyles=styles, linewidths=0.8)
    ax.clabel(contour, fontsize=5.5, fmt=lambda v: f"{v:.0e}")
    if np.nanmin(n) < 0 < np.nanmax(n):
        ax.contour(x, y, n, levels=[0.0], colors="k", linewidths=1.5)
        ax.plot([], [], "k-", lw=1.5, label=r"$n = 0$ (stability boundary)")
        ax.legend(loc="upper left")
    ax.set_xlabel(INV_PI_L)
    ax.set_ylabel(PI_M_PI_L)
    ax.set_title(r"Fig. 5: iso-$n$ lines [s$^{-1}$] (dashed: $n < 0$)")
    return fig


def _mark_unresolved(ax: plt.Axes, x: np.ndarray, y: np.ndarray, verdict: np.ndarray) -> None:
    """Open circles at the points whose verdict is unresolved (a growing mode the grid does not resolve)."""
    unresolved = verdict == VERDICTS.index("unresolved")
    if np.any(unresolved):
        ax.plot(x[unresolved], y[unresolved], "o", mfc="none", mec="k", ms=3.5, mew=0.6, label="verdict unresolved")
        ax.legend(loc="upper left")


def _signed_decades(values: np.ndarray) -> list[float]:
    """Contour levels +-10^k spanning the data (n spans several decades on either side of 0)."""
    finite = np.abs(values[np.isfinite(values) & (values != 0)])
    low, high = np.floor(np.log10(finite.min())), np.ceil(np.log10(finite.max()))
    decades = 10.0 ** np.arange(max(low, high - 6), high + 1)
    levels = sorted([*(-decades), *decades])
    return [v for v in levels if np.nanmin(values) <= v <= np.nanmax(values)]


@_styled
def plot_fig6(models: dict[float, dict[str, StabilityMap]]) -> plt.Figure:
    fig, axes = plt.subplots(1, len(models), figsize=(3.4 * len(models), 2.8), layout="constrained")
    for ax, (length, cases) in zip(np.atleast_1d(axes), models.items(), strict=True):
        for label, result in cases.items():
            ax.plot(result.masses_kg, result.first_real_1_s[0], "o-", ms=2.5, label=_math(label))
        values = np.concatenate([r.first_real_1_s[0] for r in cases.values()])
        threshold = _linear_threshold(values)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=threshold, linscale=0.5)
        ax.set_yticks(_symlog_ticks(threshold, float(np.nanmax(np.abs(values)))))
        ax.set_xlabel(r"subsatellite mass $M$ [kg]")
        ax.set_ylabel(r"real part $n$ of the first mode [s$^{-1}$]")
        ax.set_title(rf"Fig. 6: $l_0 = {length:g}$ km (symmetric-log scale)")
        ax.legend()
    return fig


@_styled
def plot_fig7(studies: list[SpectrumStudy]) -> plt.Figure:
    """Both spectra on one axis, the eigenfrequencies of each case as ticks along the top."""
    fig, ax = plt.subplots(figsize=(6.0, 3.2), layout="constrained")
    top = max(m.imag_rad_s for s in studies for m in s.stability.modes)
    for study, colour, style in zip(studies, ("C0", "C3"), ("-", "--"), strict=True):
        ax.semilogy(
            study.spectrum.omega * 1e3,
            np.maximum(study.spectrum.amplitude, 1e-4),
            style,
            color=colour,
            lw=0.7,
            label=_math(study.label),
        )
        for mode in study.stability.modes:
            ax.axvline(mode.imag_rad_s * 1e3, ymin=0.93, ymax=1.0, color=colour, lw=1.0)
    ax.set_xlim(0, 1.05 * top * 1e3)
    ax.set_ylim(1e-4, None)
    ax.set_xlabel(r"angular frequency $\varphi$ [$10^{-3}$ rad/s] (ticks on top: eigenfrequencies)")
    ax.set_ylabel(r"amplitude of $y_l(t) - y_l(0)$ [m]")
    ax.set_title(
        r"Fig. 7: spectrum of $y_l$ after a rigid rotation of the equilibrium line "
        r"($l_0 = 80$ km, $M = 1000$ kg)"
    )
    ax.legend(loc="upper right")
    return fig


@_styled
def plot_fig8(study: GrowthStudy) -> plt.Figure:
    fig, (left, right) = plt.subplots(1, 2, figsize=(6.8, 3.0), layout="constrained")
    left.plot(study.y_l_m / 1e3, study.x_l_m / 1e3, lw=0.6)
    left.invert_yaxis()
    left.set_xlabel(r"$y_l$ [km]")
    left.set_ylabel(r"$x_l$ [km]")
    left.set_title(r"Fig. 8: subsatellite path ($l_0 = 95$ km, $M = 1000$ kg)")
    right.semilogy(study.time_s, study.modal_amplitude, label="pendular modal amplitude")
    a0 = study.modal_amplitude[0]
    right.semilogy(study.time_s, a0 * np.exp(study.linear_real_1_s * study.time_s), "--", label=r"linear $n$")
    right.set_xlabel(r"time $t$ [s]")
    right.set_ylabel(r"pendular amplitude $|w^H (\xi - \xi_e)|$ (dimensionless)")
    right.set_title(
        rf"fitted $n$ = {study.fitted_real_1_s:.3e} s$^{{-1}}$, linear {study.linear_real_1_s:.3e} s$^{{-1}}$"
    )
    right.legend()
    return fig


@_styled
def plot_sweep_map(
    x: np.ndarray, y: np.ndarray, n: np.ndarray, labels: tuple[str, str], resolution: str, verdict: np.ndarray
) -> plt.Figure:
    """A two-parameter stability map (tether map): the first mode's real part n on the grid x by y
    (n of shape (x.size, y.size), NaN where a point failed) in symmetric-log colours, the stability
    boundary n = 0 drawn as a contour (Figs. 4-5), the points whose verdict is unresolved marked (verdict:
    the codes of stability.VERDICTS, same shape), the discretization in the title."""
    fig, ax = plt.subplots(figsize=(4.6, 3.6), layout="constrained")
    finite = n[np.isfinite(n)]
    limit = float(np.max(np.abs(finite))) if finite.size and np.any(finite) else 1.0
    threshold = _linear_threshold(finite if finite.size else np.ones(1), decades=4.0) or 1e-30
    norm = SymLogNorm(linthresh=threshold, vmin=-limit, vmax=limit, base=10)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    mesh = ax.pcolormesh(gx, gy, n, norm=norm, cmap="RdBu_r", shading="nearest", rasterized=True)
    if finite.size and np.min(finite) < 0 < np.max(finite):
        ax.contour(gx, gy, np.where(np.isfinite(n), n, np.nan), levels=[0.0], colors="k", linewidths=1.5)
        ax.plot([], [], "k-", lw=1.5, label=r"$n = 0$ (stability boundary)")
        ax.legend(loc="upper left")
    if np.any(~np.isfinite(n)):
        ax.plot(gx[~np.isfinite(n)], gy[~np.isfinite(n)], "x", color="0.4", ms=3, label="failed point")
    _mark_unresolved(ax, gx, gy, verdict)
    bar = fig.colorbar(mesh, ax=ax, ticks=_symlog_ticks(threshold, limit) if threshold < limit else None)
    bar.set_label(r"real part of the first eigenvalue $n$ [s$^{-1}$]")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(f"first-mode $n$; resolution: {resolution}", fontsize=7.5)
    ax.grid(False)
    return fig
