"""Study figures: the step responses (the paper's Fig. 4-6). matplotlib only in plot modules."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def plot_step_responses(out_dir: Path, runs: dict[str, np.ndarray], columns: Sequence[str]):
    """Figures 4-6: psi and theta against the set point and its +-5 % band, overlaid."""
    idx = {k: i for i, k in enumerate(columns)}
    files = []
    styles = {"flc": "b-", "flc_literal": "g:", "pd": "r-.", "pd_tuned": "m--"}
    for angle, setp, fname in (
        ("psi", "psi_d", "step_psi.png"),
        ("theta", "theta_d", "step_theta.png"),
    ):
        fig, ax = plt.subplots(figsize=(8, 4))
        any_rows = next(iter(runs.values()))
        t = any_rows[:, idx["t"]]
        sp = any_rows[0, idx[setp]]
        ax.axhline(sp, color="k", lw=0.8, label="set point")
        ax.fill_between(t, 0.95 * sp, 1.05 * sp, color="0.85", label="±5 % band")
        for name, rows in runs.items():
            ax.plot(t, rows[:, idx[angle]], styles.get(name, "-"), label=name, lw=1.5)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"{angle} (rad)")
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title(f"Step response of {angle}: FLC against PD")
        fig.tight_layout()
        fig.savefig(out_dir / fname, dpi=110)
        plt.close(fig)
        files.append(out_dir / fname)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for ax, col, label in ((axes[0], "tau5", "tau_q (N m)"), (axes[1], "tau6", "tau_r (N m)")):
        for name, rows in runs.items():
            ax.plot(rows[:, idx["t"]], rows[:, idx[col]], styles.get(name, "-"), label=name)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out_dir / "step_torques.png", dpi=110)
    plt.close(fig)
    files.append(out_dir / "step_torques.png")
    return files
