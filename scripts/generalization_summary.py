#!/usr/bin/env python3
"""Summary of the generalization study: per scene and configuration, and the
means over the tune and the test split (results/generalization/summary.md).

    scripts/generalization_summary.py SWEEP_DIR OUT.md [POINTS.jsonl]

SWEEP_DIR is a `hairlab sweep` folder of experiments/studies/generalization.json
(its rows.jsonl: each row has "split", options.config and the evaluation's
flattened metrics); POINTS.jsonl, the output of `hairlab sweep --study STUDY
--list`, keeps only the study's current points and lists those without a row
(a run stopped part way). Per scene, each value is the mean over the seeds that ran;
a split's mean is the mean over its scenes of those (each scene weighs the
same). Defaults may be chosen on tune scenes only: the test rows are reported,
never tuned on.
"""
import json
import math
import os
import sys
from collections import defaultdict

VIEWS = ["back", "left", "right"]
COLUMNS = [
    # (header, function of a row's metrics -> value or None, format)
    ("F1 2mm/20°", lambda m: m.get("strands.f1.2mm_20deg"), "{:.3f}"),
    ("null F1", lambda m: m.get("null_model.f1.2mm_20deg"), "{:.3f}"),
    ("margin", lambda m: diff(m.get("strands.f1.2mm_20deg"), m.get("null_model.f1.2mm_20deg")),
     "{:+.3f}"),
    ("precision", lambda m: m.get("strands.precision.2mm_20deg"), "{:.3f}"),
    ("null precision", lambda m: m.get("null_model.precision.2mm_20deg"), "{:.3f}"),
    ("mean error mm", lambda m: m.get("strands.mean_error_mm.pred_to_true"), "{:.2f}"),
] + [
    ("orient. med. " + v, (lambda v: lambda m: m.get(f"sensors.{v}.orientation_error_deg.median"))(v),
     "{:.1f}") for v in VIEWS
] + [
    ("mask IoU " + v, (lambda v: lambda m: m.get(f"sensors.{v}.mask_iou"))(v), "{:.3f}")
    for v in VIEWS
] + [
    ("incoh. " + v, (lambda v: lambda m: m.get(f"difficulty.{v}.truth_incoherence_deg"))(v),
     "{:.2f}") for v in VIEWS
]


def diff(a, b):
    return None if a is None or b is None else a - b


def mean(values):
    values = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return sum(values) / len(values) if values else None


def fmt(value, pattern):
    return "–" if value is None else pattern.format(value)


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    sweep_dir, out_path = sys.argv[1], sys.argv[2]
    # Scene -> split from the split files (rows of scenes listed by file have no "split").
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    split_of = {}
    for name in ["tune", "test"]:
        split = json.load(open(os.path.join(root, "experiments", "splits", name + ".json")))
        for scene in split["scenes"]:
            split_of[scene + ".json"] = split.get("name", name)
    # Only the points the study has now (a scene file that changed leaves rows
    # of its old points behind): `hairlab sweep --list` of the study.
    current = None
    listed = []
    if len(sys.argv) == 4:
        listed = [json.loads(line) for line in open(sys.argv[3]) if line.strip()]
        current = {p["config_hash"] for p in listed}
    rows = [json.loads(line) for line in open(f"{sweep_dir}/rows.jsonl") if line.strip()]
    if current is not None:
        rows = [r for r in rows if r["config_hash"] in current]
    for r in rows:
        r["split"] = r.get("split") or split_of.get(r["scene"], "")
    # Later rows of a point (re-runs) replace earlier ones.
    by_hash = {}
    for r in rows:
        by_hash[r["config_hash"]] = r
    rows = list(by_hash.values())
    failed = [r for r in rows if r.get("status") != "ok"]
    ok = [r for r in rows if r.get("status") == "ok"]
    # Points of the study without a row yet (a run stopped part way).
    have = {r["config_hash"] for r in rows}
    missing = [p for p in listed if p["config_hash"] not in have]

    # (config, split, scene) -> list of per-seed rows
    groups = defaultdict(list)
    seeds = defaultdict(set)
    order = []
    for r in ok:
        config = r.get("options", {}).get("config", "default")
        key = (config, r.get("split", ""), r["scene"])
        if key not in groups:
            order.append(key)
        groups[key].append(r)
        seeds[key].add(r["seed"])
    configs = sorted({k[0] for k in order}, key=lambda c: (c != "paper", c))
    splits = [s for s in ["tune", "test"] if any(k[1] == s for k in order)]

    def scene_values(key):
        return [mean([c[1](r) for r in groups[key]]) for c in COLUMNS]

    lines = ["# Generalization: tune and test, the paper's configuration and the defaults", ""]
    lines.append(
        f"{len(ok)} ok rows, {len(failed)} failed, {len(missing)} not run; seeds per scene in the "
        "tables. "
        "Each value is the mean over the scene's seeds; a split's mean is the mean over its "
        "scenes. Guides (strands.*) at 2 mm / 20°; margin = F1 minus the null model's F1; "
        "orientation error median and mask IoU (computed mask) per view; incoh. = the truth's "
        "orientation incoherence (eval/difficulty.h). **A default may be chosen on tune scenes "
        "only; test scenes are reported, never tuned on.** `paper` is configs/paper.json, "
        "`default` hairlab's defaults.")
    lines.append("")
    header = "| split | scene | seeds | " + " | ".join(c[0] for c in COLUMNS) + " |"
    rule = "|" + "---|" * (3 + len(COLUMNS))

    means = {}
    for config in configs:
        lines.append(f"## Configuration `{config}` (tune and test)")
        lines.append("")
        lines.append(header)
        lines.append(rule)
        for split in splits:
            keys = [k for k in order if k[0] == config and k[1] == split]
            for key in keys:
                values = scene_values(key)
                lines.append(f"| {split} | {key[2].removesuffix('.json')} | "
                             f"{','.join(str(s) for s in sorted(seeds[key]))} | " +
                             " | ".join(fmt(v, c[2]) for v, c in zip(values, COLUMNS)) + " |")
            per_scene = [scene_values(k) for k in keys]
            m = [mean([v[i] for v in per_scene]) for i in range(len(COLUMNS))]
            means[(config, split)] = (m, len(keys))
            lines.append(f"| **{split} mean** | {len(keys)} scenes | | " +
                         " | ".join(fmt(v, c[2]) for v, c in zip(m, COLUMNS)) + " |")
        lines.append("")

    lines.append("## Means over tune and over test, paper against default")
    lines.append("")
    lines.append("| configuration | split | scenes | " + " | ".join(c[0] for c in COLUMNS) + " |")
    lines.append(rule)
    for split in splits:
        for config in configs:
            if (config, split) not in means:
                continue
            m, n = means[(config, split)]
            lines.append(f"| {config} | {split} | {n} | " +
                         " | ".join(fmt(v, c[2]) for v, c in zip(m, COLUMNS)) + " |")
    lines.append("")
    if missing:
        lines.append("## Points not run")
        lines.append("")
        for p in missing:
            config = p.get("options", {}).get("config", "default")
            split = p.get("split") or split_of.get(p["scene"], "")
            lines.append(f"- {split} {p['scene'].removesuffix('.json')} seed {p['seed']} `{config}`")
        lines.append("")
    if failed:
        lines.append("## Failed points")
        lines.append("")
        for r in failed:
            config = r.get("options", {}).get("config", "default")
            error = (r.get("error") or "").replace("\n", " ")[:300]
            lines.append(f"- {r.get('split', '')} {r['scene']} seed {r['seed']} `{config}`: {error}")
        lines.append("")
    with open(out_path, "w") as f:
        f.write("\n".join(lines))


if __name__ == "__main__":
    main()
