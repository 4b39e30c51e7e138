#!/usr/bin/python3
"""hairlab's point-to-plane ICP against Open3D's on the same clouds and start.

Runs `hairlab reconstruct` three times on a synthetic capture: once with
icp.enabled=false (its clouds/<sensor>.ply are then the clouds in the frame of
the capture's calibration: the common start), once with ICP (its rig.json holds
hairlab's estimate, summary.json its ICP time), and once with ICP restricted to
plain point-to-plane ICP ("points only": no room planes, no pixel selection,
25 iterations, no hair-bias removal), so the table shows what the planes and
the hair handling add. Open3D's
registration_icp (point-to-plane, Huber loss, the same two correspondence
gates) then aligns the same start clouds, every 2nd point as hairlab's
source_stride. Both are scored against truth/rig.json relative to the
reference sensor (the evaluation's alignment metric).

  /usr/bin/python3 bench/icp_vs_open3d.py --capture CAP [--hairlab build/hairlab] [--work /tmp/icpcmp]

Needs Debian's python3-open3d.
"""
import argparse
import json
import os
import subprocess
import time

import numpy as np
import open3d as o3d


def rigid(j):
    t = np.eye(4)
    t[:3, :3] = np.array(j["rotation"], dtype=float)
    t[:3, 3] = np.array(j["translation_m"], dtype=float)
    return t


def errors(est_ref, est_s, true_ref, true_s):
    e = np.linalg.inv(np.linalg.inv(est_ref) @ est_s) @ (np.linalg.inv(true_ref) @ true_s)
    ang = np.degrees(np.arccos(np.clip((np.trace(e[:3, :3]) - 1) / 2, -1, 1)))
    return ang, np.linalg.norm(e[:3, 3]) * 1e3


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--capture", required=True)
    ap.add_argument("--hairlab", default="build/hairlab")
    ap.add_argument("--work", default="/tmp/hairlab_icp_vs_open3d")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    start = os.path.join(args.work, "start")
    ours = os.path.join(args.work, "hairlab")
    common = [args.hairlab, "reconstruct", "--capture", args.capture, "--no-figures", "--quiet",
              "--set", "children.enabled=false"]
    subprocess.run(common + ["--out", start, "--set", "icp.enabled=false"], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run(common + ["--out", ours], check=True, stdout=subprocess.DEVNULL)
    points_only = os.path.join(args.work, "points_only")
    subprocess.run(common + ["--out", points_only, "--set", "icp.use_planes=false",
                             "--set", "icp.hair_bias=none",
                             "--set", "icp.max_iterations=25", "--set", "icp.max_incidence_deg=90",
                             "--set", "icp.edge_margin_px=0", "--set", "icp.max_fit_rms_m=0",
                             "--set", "icp.plane_normals=false"], check=True, stdout=subprocess.DEVNULL)

    cap = json.load(open(os.path.join(args.capture, "capture.json")))
    truth = json.load(open(os.path.join(args.capture, "truth", "rig.json")))["sensors"]
    est = json.load(open(os.path.join(ours, "rig.json")))["sensors"]
    ref = cap["reference_sensor"]
    calib = {s["name"]: rigid(s["world_from_depth"]) for s in cap["sensors"]}
    icp_s = json.load(open(os.path.join(ours, "summary.json")))["stages"]["icp"]["seconds"]
    icp_p = json.load(open(os.path.join(points_only, "summary.json")))["stages"]["icp"]["seconds"]
    est_p = json.load(open(os.path.join(points_only, "rig.json")))["sensors"]

    target = o3d.io.read_point_cloud(os.path.join(start, "clouds", ref + ".ply"))
    rows = []
    o3d_total = 0.0
    for name in calib:
        if name == ref:
            continue
        source = o3d.io.read_point_cloud(os.path.join(start, "clouds", name + ".ply"))
        source = source.uniform_down_sample(2)
        t0 = time.perf_counter()
        est_t = np.eye(4)
        for gate, iters in ((0.04, 20), (0.006, 20)):
            loss = o3d.pipelines.registration.HuberLoss(k=0.003)
            r = o3d.pipelines.registration.registration_icp(
                source, target, gate, est_t,
                o3d.pipelines.registration.TransformationEstimationPointToPlane(loss),
                o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=iters))
            est_t = r.transformation
        dt = time.perf_counter() - t0
        o3d_total += dt
        true_ref, true_s = rigid(truth[ref]["world_from_depth"]), rigid(truth[name]["world_from_depth"])
        start_err = errors(calib[ref], calib[name], true_ref, true_s)
        o3d_err = errors(calib[ref], est_t @ calib[name], true_ref, true_s)
        our_err = errors(rigid(est[ref]["world_from_depth"]), rigid(est[name]["world_from_depth"]),
                         true_ref, true_s)
        pts_err = errors(rigid(est_p[ref]["world_from_depth"]), rigid(est_p[name]["world_from_depth"]),
                         true_ref, true_s)
        rows.append((name, start_err, our_err, pts_err, o3d_err, dt, r.fitness))
    print(f"{'sensor':8s} {'start deg/mm':>15s} {'hairlab deg/mm':>15s} {'points-only':>15s} "
          f"{'open3d deg/mm':>15s}  open3d s")
    for name, s, h, p, o, dt, fit in rows:
        print(f"{name:8s} {s[0]:6.3f}/{s[1]:7.2f} {h[0]:6.3f}/{h[1]:7.2f} {p[0]:6.3f}/{p[1]:7.2f} "
              f"{o[0]:6.3f}/{o[1]:7.2f}  {dt:.3f}")
    print(f"time (wall): hairlab icp stage {icp_s:.3f} s (all sensors; points-only {icp_p:.3f} s), "
          f"open3d {o3d_total:.3f} s (all sensors); load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
