#!/usr/bin/env python3
"""Collects the paper's Figures 2-10 from reconstructions.

Usage: scripts/paper_figures.py RECON_DIR NO_CONNECT_DIR SHORT_ONLY_DIR OUT_DIR [SENSOR]

RECON_DIR is `hairlab reconstruct` of the default capture with figures (the
default settings); NO_CONNECT_DIR and SHORT_ONLY_DIR the same capture with
connect3d.enabled=false and with connect3d.long_enabled=false, each with its
guides converted to guides.obj (scripts/paper_figures.sh does all of this).

  fig2-fig5   the 2D pipeline of one sensor (RECON_DIR/<SENSOR>/figures/, default "back")
  fig6, fig9, fig10   RECON_DIR/figures/
  fig7        guides before and after the short-distance connection
  fig8        guides after the short-distance connection and after the long-distance one
Figures 7 and 8 of the paper are diagrams of the connection rules; here they show
the rules' effect on this capture: each guide strand in its own colour, seen
from the reference sensor, so strands that were joined appear as one longer curve.
Every image is downscaled to at most 1000 px wide and saved as a palette PNG.
"""
import os
import random
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from PIL import Image  # noqa: E402

MAX_WIDTH = 1000


def save_small(src, dst, crop=None):
    im = Image.open(src).convert("RGB")
    if crop is not None:
        im = im.crop(crop)
    if im.width > MAX_WIDTH:
        im = im.resize((MAX_WIDTH, round(im.height * MAX_WIDTH / im.width)), Image.LANCZOS)
    im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)


def read_obj_polylines(path):
    vertices, lines = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                _, x, y, z = line.split()[:4]
                vertices.append((float(x), float(y), float(z)))
            elif line.startswith("l "):
                lines.append([int(i) - 1 for i in line.split()[1:]])
    return [[vertices[i] for i in l] for l in lines]


def draw_strands(ax, strands, title):
    # The reference sensor's camera frame (OpenCV: x right, y down): its own view.
    rng = random.Random(1)
    segs = [[(p[0], -p[1]) for p in s] for s in strands if len(s) >= 2]
    colors = [matplotlib.colors.hsv_to_rgb((rng.random(), 0.85, 0.85)) for _ in segs]
    ax.add_collection(LineCollection(segs, colors=colors, linewidths=0.7))
    # Limits from the 1st-99th percentiles, so a few stray guides do not shrink the head.
    xs = sorted(p[0] for s in segs for p in s)
    ys = sorted(p[1] for s in segs for p in s)
    if xs:
        lo, hi = int(0.01 * len(xs)), int(0.99 * len(xs)) - 1
        mx, my = 0.15 * (xs[hi] - xs[lo]), 0.15 * (ys[hi] - ys[lo])
        ax.set_xlim(xs[lo] - mx, xs[hi] + mx)
        ax.set_ylim(ys[lo] - my, ys[hi] + my)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    length = sum(
        sum(((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2) ** 0.5 for a, b in zip(s, s[1:]))
        for s in strands)
    mean_mm = 1000 * length / max(1, len(strands))
    ax.set_title(f"{title}\n{len(strands)} guides, mean length {mean_mm:.0f} mm", fontsize=10)


def before_after(before, after, titles, suptitle, dst, tmp):
    fig, axes = plt.subplots(1, 2, figsize=(9, 6.4))
    draw_strands(axes[0], read_obj_polylines(before), titles[0])
    draw_strands(axes[1], read_obj_polylines(after), titles[1])
    fig.suptitle(suptitle, fontsize=11)
    fig.tight_layout()
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    save_small(tmp, dst)


def main():
    if len(sys.argv) not in (5, 6):
        sys.exit(__doc__)
    recon, no_connect, short_only, out = sys.argv[1:5]
    sensor = sys.argv[5] if len(sys.argv) == 6 else "back"
    os.makedirs(out, exist_ok=True)
    sources = {
        "fig2_gabor_response.png": os.path.join(recon, sensor, "figures", "fig2_gabor_response.png"),
        "fig3_enhanced.png": os.path.join(recon, sensor, "figures", "fig3_enhanced.png"),
        "fig4_segments.png": os.path.join(recon, sensor, "figures", "fig4_segments.png"),
        "fig5_strands.png": os.path.join(recon, sensor, "figures", "fig5_strands.png"),
        "fig6_aligned_clouds.png": os.path.join(recon, "figures", "fig6_aligned_clouds.png"),
        "fig9_guides_connection.png": os.path.join(recon, "figures", "fig9_guides_connection.png"),
        "fig10_model.png": os.path.join(recon, "figures", "fig10_model.png"),
    }
    missing = [p for p in sources.values() if not os.path.exists(p)]
    if missing:
        sys.exit("paper_figures: missing " + ", ".join(missing))
    # Figures 2-5 are full colour frames: crop them to the hair (the Gabor
    # response is black outside it) with a margin.
    box = Image.open(sources["fig2_gabor_response.png"]).convert("L").point(lambda v: 255 if v > 8 else 0).getbbox()
    crop = None
    if box is not None:
        w, h = Image.open(sources["fig2_gabor_response.png"]).size
        m = 60
        crop = (max(0, box[0] - m), max(0, box[1] - m), min(w, box[2] + m), min(h, box[3] + m))
    for name, src in sources.items():
        save_small(src, os.path.join(out, name), crop if name[:4] in ("fig2", "fig3", "fig4", "fig5") else None)
    tmp = os.path.join(out, ".tmp.png")
    before_after(os.path.join(no_connect, "guides.obj"), os.path.join(short_only, "guides.obj"),
                 ("before 3D connection", "after short-distance connection"),
                 "Figure 7: short-distance connection (each guide its own colour)",
                 os.path.join(out, "fig7_short_connection.png"), tmp)
    before_after(os.path.join(short_only, "guides.obj"), os.path.join(recon, "guides.obj"),
                 ("after short-distance connection", "after long-distance connection"),
                 "Figure 8: long-distance connection (each guide its own colour)",
                 os.path.join(out, "fig8_long_connection.png"), tmp)
    os.remove(tmp)
    print(f"paper_figures: {len(sources) + 2} figures in {out}")


if __name__ == "__main__":
    main()
