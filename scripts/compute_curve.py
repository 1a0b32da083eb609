#!/usr/bin/env python3
"""Draws issue 48's compute-to-quality curve from its CSV of dev evaluations.

Usage: python3 scripts/compute_curve.py assets/models/v2/compute_curve.csv OUT.png

One line per design; x is training compute (TFLOP of matrix products), the panels are the act
recognised by each judge (with 95% intervals, and the judges' own accuracy on corpus windows
as a dashed line), the beat margin interval (the corpus's own margin dashed), the stroke
correlation (the gesture speed against the speech's energy, the corpus's own dashed) and the
FGD (the corpus-to-corpus floor dashed). Needs matplotlib (pip install matplotlib).
"""

import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def number(text):
    return float(text) if text.strip() else None


def main(source, target):
    with open(source, newline="") as f:
        rows = [r for r in csv.DictReader(f) if not r["design"].startswith("#")]
    floors = rows[0]
    designs = defaultdict(list)
    for r in rows:
        designs[r["design"]].append(r)
    fig, axes = plt.subplots(1, 5, figsize=(21, 4.2))
    panels = [
        ("gesture", "gesture judge: act recognised (%)", "gesture_own"),
        ("nao", "NAO judge: act recognised (%)", "nao_own"),
        ("margin", "beat margin (aligned - shifted)", "corpus_margin"),
        ("stroke_r", "strokes: speed vs speech energy (r)", "corpus_stroke_r"),
        ("fgd", "FGD (lower is better)", "fgd_floor"),
    ]
    for ax, (key, title, floor_key) in zip(axes, panels):
        for name, points in designs.items():
            points = sorted(points, key=lambda r: float(r["tflop"]))
            xs, ys, lo, hi = [], [], [], []
            for r in points:
                value = number(r.get(key, "")) if key != "margin" else None
                if key == "margin":
                    low, high = number(r["margin_lo"]), number(r["margin_hi"])
                    if low is None:
                        continue
                    value = (low + high) / 2
                    lo.append(value - low)
                    hi.append(high - value)
                elif value is None:
                    continue
                elif key in ("gesture", "nao"):
                    lo.append(value - number(r[key + "_lo"]))
                    hi.append(number(r[key + "_hi"]) - value)
                elif key == "stroke_r":
                    lo.append(value - number(r["stroke_lo"]))
                    hi.append(number(r["stroke_hi"]) - value)
                xs.append(float(r["tflop"]))
                ys.append(value)
            if not xs:
                continue
            if lo:
                ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, label=name)
            else:
                ax.plot(xs, ys, marker="o", label=name)
        floor = number(floors[floor_key])
        ax.axhline(floor, color="grey", linestyle="--", linewidth=1)
        if key in ("margin", "stroke_r"):
            ax.axhline(0.0, color="black", linewidth=0.8)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("training compute (TFLOP)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        "Issue 48, dev split: dashed = the judges' own accuracy, the corpus's margin and stroke correlation, the FGD floor",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(target, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
