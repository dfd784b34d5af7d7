"""The figures of `clampopt modal`: contact participation and the modal sweep along a pass."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.io.plots.style import LINESTYLES, _figure, _legend_below, _save, _title


def participation(path, names, frequencies_hz, contact_participation, headline: str = "Contact participation",
                  model: str = "rigid", min_share: float = 0.05) -> Path:
    """Strain-energy share of each contact spring (summed over its three directions) in each
    mode (docs/model.md Section 4). Modes with less than ``min_share`` of their strain energy
    in the contacts (the flexible workpiece's own bending modes) are listed, not drawn."""
    share = np.asarray(contact_participation, float)
    share = share.sum(axis=2) if share.ndim == 3 else share
    f = np.asarray(frequencies_hz, float)
    keep = np.flatnonzero(share.sum(axis=1) >= min_share)
    left_out = [i for i in range(len(f)) if i not in set(keep)]
    shown = share[keep] if len(keep) else share[:1] * 0
    fig, axes = _figure(figsize=(2.2 + 0.75 * len(names), 1.4 + 0.42 * max(len(keep), 1)))
    ax = axes[0, 0]
    vmax = max(shown.max(initial=0.0), 1e-12)
    im = ax.imshow(shown, cmap="viridis", vmin=0, vmax=vmax, aspect="auto")
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(keep)), [f"mode {i + 1}: {f[i]:.1f} Hz" for i in keep])
    for r in range(shown.shape[0]):
        for c in range(shown.shape[1]):
            ax.text(c, r, f"{shown[r, c]:.2f}", ha="center", va="center", fontsize=7,
                    color="w" if shown[r, c] < 0.6 * vmax else "k")
    ax.set_xlabel("contact")
    ax.set_ylabel("mode: natural frequency (Hz)")
    fig.colorbar(im, ax=ax, label="share of the mode's strain energy (1)")
    what = "rigid workpiece on contact springs" if model == "rigid" else "flexible FE workpiece on contact springs"
    note = what
    if left_out:
        note += (f"; modes {_mode_list(left_out)} ({f[left_out[0]]:.0f}–{f[left_out[-1]]:.0f} Hz) not shown: "
                 f"< {100 * min_share:g} % of their strain energy in the contacts")
    _title(fig, headline, note)
    return _save(fig, path)


def _mode_list(indices) -> str:
    """0-based mode indices -> '7–12' when consecutive, else '3, 7, 9' (1-based)."""
    idx = [i + 1 for i in indices]
    return f"{idx[0]}–{idx[-1]}" if len(idx) > 2 and idx == list(range(idx[0], idx[-1] + 1)) else \
        ", ".join(map(str, idx))


def modal_sweep(path, pass_index, frequencies_hz, tooth_frequency_hz: float, stripes_per_level: int,
                headline: str = "Fixture modes against pass") -> Path:
    """Natural frequencies against pass, with the tooth-passing frequency and its harmonics
    (labelled outside the axes, on the right, so no label sits on a curve)."""
    pass_index = np.asarray(pass_index)
    freq = np.asarray(frequencies_hz, float)
    fig, axes = _figure(figsize=(10, 4.8))
    ax = axes[0, 0]
    for k in range(freq.shape[1]):
        ax.plot(pass_index, freq[:, k], lw=1.5, ls=LINESTYLES[k // 10 % 4], label=f"mode {k + 1}")
    top = freq.max() * 1.1
    h = 1
    harmonics = []
    while h * tooth_frequency_hz <= top:
        ax.axhline(h * tooth_frequency_hz, color="k", ls=":", lw=0.9)
        harmonics.append(h * tooth_frequency_hz)
        h += 1
    sec = ax.secondary_yaxis("right")
    sec.set_yticks(harmonics, [f"{i + 1}× tooth {v:.0f} Hz" for i, v in enumerate(harmonics)], fontsize=7)
    sec.set_ylabel("tooth-passing harmonics (Hz)", fontsize=8)
    for b in range(stripes_per_level, int(pass_index[-1]), stripes_per_level or 1 << 30):
        ax.axvline(b + 0.5, color="0.88", lw=0.5, zorder=0)
    ax.set_xlabel("pass (thin grey lines: level boundaries)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_ylim(0, top)
    ax.set_xlim(pass_index[0], pass_index[-1])
    h, lab = ax.get_legend_handles_labels()
    _legend_below(fig, h, lab, ncol=min(len(lab), 8))
    _title(fig, headline, f"mode 1: {freq[0, 0]:.1f} Hz at pass {pass_index[0]}, {freq[-1, 0]:.1f} Hz at pass "
                          f"{pass_index[-1]}; dotted: tooth-passing frequency {tooth_frequency_hz:.1f} Hz and harmonics")
    return _save(fig, path)
