#!/usr/bin/env python3
"""Plots a sweep summary: each metric against each parameter.

Usage: scripts/plot_sweep.py SWEEP_DIR

Reads SWEEP_DIR/summary/effects.csv (written by `hairlab sweep summary`) and
writes SWEEP_DIR/summary/plots/<metric>.png: one panel per parameter, the
marginal mean over seeds with the seeds' standard deviation as error bars, and
each seed's mean as a small dot. Numeric parameters get a numeric x axis,
others (booleans, scene names) one position per value. Needs matplotlib
(Debian: python3-matplotlib); `hairlab sweep summary` runs this when it finds
it and skips the plots with a message otherwise.
"""
import csv
import os
import sys
from collections import OrderedDict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def as_number(text):
    if text in ("true", "false"):
        return None
    try:
        return float(text)
    except ValueError:
        return None


def lower_is_better(metric):
    return "error" in metric


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: plot_sweep.py SWEEP_DIR")
    summary = os.path.join(sys.argv[1], "summary")
    effects_csv = os.path.join(summary, "effects.csv")
    if not os.path.exists(effects_csv):
        sys.exit(f"{effects_csv}: not found (run `hairlab sweep summary --out {sys.argv[1]}` first)")
    # metric -> factor -> list of (value text, mean, sd, per-seed means)
    data = OrderedDict()
    with open(effects_csv, newline="") as f:
        for row in csv.DictReader(f):
            per_seed = []
            for item in filter(None, row["per_seed"].split(";")):
                per_seed.append(float(item.split(":", 1)[1]))
            sd = float(row["sd_over_seeds"]) if row["sd_over_seeds"] else 0.0
            data.setdefault(row["metric"], OrderedDict()).setdefault(row["factor"], []).append(
                (row["value"], float(row["mean"]), sd, per_seed))
    out = os.path.join(summary, "plots")
    os.makedirs(out, exist_ok=True)
    for old in os.listdir(out):
        if old.endswith(".png"):
            os.remove(os.path.join(out, old))
    for metric, factors in data.items():
        n = len(factors)
        cols = min(n, 4)
        rows = (n + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.9 * rows), squeeze=False, sharey=True)
        for i, (factor, points) in enumerate(factors.items()):
            ax = axes[i // cols][i % cols]
            numbers = [as_number(p[0]) for p in points]
            numeric = all(x is not None for x in numbers) and len(points) > 1
            xs = numbers if numeric else list(range(len(points)))
            means = [p[1] for p in points]
            sds = [p[2] for p in points]
            ax.errorbar(xs, means, yerr=sds, fmt="o-" if numeric else "o", capsize=3, color="C0")
            for x, p in zip(xs, points):
                ax.plot([x] * len(p[3]), p[3], ".", color="C1", alpha=0.6, markersize=4)
            if not numeric:
                ax.set_xticks(xs)
                ax.set_xticklabels([p[0] for p in points], rotation=20 if len(points) > 3 else 0, fontsize=8)
                ax.set_xlim(-0.5, len(points) - 0.5)
            ax.set_xlabel(factor, fontsize=8)
            ax.tick_params(labelsize=8, labelleft=True)
            ax.grid(alpha=0.3)
        for j in range(n, rows * cols):
            axes[j // cols][j % cols].axis("off")
        arrow = "lower is better" if lower_is_better(metric) else "higher is better"
        fig.suptitle(f"{metric} ({arrow}; mean ± sd over seeds, dots: seeds)", fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(out, metric.replace("/", "_") + ".png"), dpi=90)
        plt.close(fig)
    print(f"plot_sweep: {len(data)} plots in {out}")


if __name__ == "__main__":
    main()
