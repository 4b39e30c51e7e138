#!/usr/bin/env python3
"""Summary of the realism study: per sensor effect and scene, what switching
it from the default costs (results/realism/summary.md).

    scripts/realism_summary.py SWEEP_DIR OUT.md

SWEEP_DIR is a `hairlab sweep` folder of experiments/studies/realism.json, a
one-at-a-time design around the current defaults (each axis's first value):
its rows.jsonl has each point's scene_options and the evaluation's flattened
metrics. A point is named by the one axis that differs from the centre. Per
scene each value is the mean over the seeds that ran (each seed's value in
the F1 column), and the change from the centre beside it. Scenes are labelled
with their split (experiments/splits/): nothing here was tuned on a test scene.
"""
import json
import os
import sys
from collections import defaultdict

VIEWS = ["back", "left", "right"]
SIDES = ["left", "right"]


def mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def diff(a, b):
    return None if a is None or b is None else a - b


# (header, function of a row -> value or None, format, format of the change)
COLUMNS = [
    ("F1 2mm/20°", lambda m: m.get("strands.f1.2mm_20deg"), "{:.3f}", "{:+.3f}"),
    ("margin", lambda m: diff(m.get("strands.f1.2mm_20deg"), m.get("null_model.f1.2mm_20deg")),
     "{:+.3f}", "{:+.3f}"),
    ("mean error mm", lambda m: m.get("strands.mean_error_mm.pred_to_true"), "{:.2f}", "{:+.2f}"),
    ("orient. median °", lambda m: mean(
        [m.get(f"sensors.{v}.orientation_error_deg.median") for v in VIEWS]), "{:.2f}", "{:+.2f}"),
    ("mask IoU", lambda m: mean([m.get(f"sensors.{v}.mask_iou") for v in VIEWS]), "{:.3f}",
     "{:+.3f}"),
    ("align. rot. °", lambda m: mean(
        [m.get(f"alignment.{s}.rotation_error_deg") for s in SIDES]), "{:.3f}", "{:+.3f}"),
    ("align. trans. mm", lambda m: mean(
        [m.get(f"alignment.{s}.translation_error_mm") for s in SIDES]), "{:.2f}", "{:+.2f}"),
]


def load_splits(repo):
    splits = {}
    for split in ("tune", "test"):
        path = os.path.join(repo, "experiments", "splits", split + ".json")
        with open(path) as f:
            data = json.load(f)
        for name in data["scenes"] if isinstance(data, dict) else data:
            splits[os.path.splitext(os.path.basename(name))[0]] = split
    return splits


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sweep, out = sys.argv[1], sys.argv[2]
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    splits = load_splits(repo)
    with open(os.path.join(sweep, "study.json")) as f:
        study = json.load(f)
    axes = study["axes"]
    centre = {path: values[0] for path, values in axes.items()}
    rows = []
    with open(os.path.join(sweep, "rows.jsonl")) as f:
        for line in f:
            row = json.loads(line)
            if row.get("status") == "ok":
                rows.append(row)
    if not rows:
        sys.exit(f"{sweep}/rows.jsonl: no rows with status ok")

    def axis_value(row, path):
        # A linked axis ("a+b+c") is a list of the scene options it sets.
        parts = [p[len("scene."):] for p in path.split("+")]
        values = [row["scene_options"].get(p) for p in parts]
        return values[0] if len(values) == 1 else values

    def variant(row):
        changed = [p for p in axes if axis_value(row, p) != centre[p]]
        if len(changed) > 1:
            sys.exit(f"row {row['config_hash']}: more than one axis off the centre: {changed}")
        if not changed:
            return "centre (defaults)"
        path = changed[0]
        return f"{path.split('+')[0]}" + ("+..." if "+" in path else "") + \
            f" = {json.dumps(axis_value(row, path))}"

    groups = defaultdict(list)  # (variant, scene) -> rows
    order = []
    for row in rows:
        scene = os.path.splitext(os.path.basename(row["scene"]))[0]
        key = (variant(row), scene)
        if key[0] not in order:
            order.append(key[0])
        groups[key].append(row)
    order.sort(key=lambda v: (not v.startswith("centre"), v))
    scenes = sorted({s for _, s in groups}, key=lambda s: (splits.get(s, "?") != "tune", s))

    lines = ["# Realism study: what each sensor effect costs", "",
             f"{len(rows)} ok rows of `{study.get('name', 'realism')}`, seeds "
             f"{', '.join(str(s) for s in sorted({r['seed'] for r in rows}))}. One sensor effect "
             "at a time switched from its default (the centre row); per scene the mean over "
             "the seeds (the F1 column also gives each seed's value), and in brackets the "
             "change from the centre. Orientation error and mask IoU are means over the three "
             "views, alignment over the two non-reference sensors. Written by "
             "scripts/realism_summary.py.", ""]
    for scene in scenes:
        split = splits.get(scene, "unknown split")
        lines += [f"## {scene} ({split})", ""]
        lines.append("| setting | " + " | ".join(c[0] for c in COLUMNS) + " |")
        lines.append("|---" * (len(COLUMNS) + 1) + "|")
        base = groups.get((order[0], scene), [])
        base_means = [mean([c[1](r) for r in base]) for c in COLUMNS]
        for name in order:
            group = sorted(groups.get((name, scene), []), key=lambda r: r["seed"])
            if not group:
                continue
            cells = []
            for k, (header, fn, fmt, dfmt) in enumerate(COLUMNS):
                value = mean([fn(r) for r in group])
                cell = "–" if value is None else fmt.format(value)
                if k == 0:
                    cell += " (" + ", ".join(
                        "–" if fn(r) is None else fmt.format(fn(r)) for r in group) + ")"
                if name != order[0] and value is not None and base_means[k] is not None:
                    cell += " [" + dfmt.format(value - base_means[k]) + "]"
                cells.append(cell)
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
