#!/usr/bin/env python3
"""MSSD and MSPD average recall of a BOP results CSV against a BOP dataset folder, as the BOP
challenge defines them (Hodaň et al., "BOP Challenge 2020 on 6D Object Localization", sec. 2.2),
written here from that definition with numpy (the BOP toolkit itself is not installable here).
VSD is not computed.

  MSSD = min over the part's symmetries S of max over its vertices x of |P_est x - P_gt S x|
  MSPD = the same with both sides projected to the image by cam_K [px]
  targets: the ground-truth instances at least 10 % visible (visib_fract >= 0.1)
  per image and object, the estimates of highest score, as many as there are targets, each
  matched in score order to the unmatched target of least error below the threshold
  AR_MSSD: the mean recall over thresholds 0.05, 0.10, ..., 0.50 of the part's diameter
  AR_MSPD: the mean recall over thresholds 5, 10, ..., 50 px (times image width / 640)

Usage: scripts/bop_metrics.py DIR [RESULTS.csv] [--json]
  DIR as `binpick export STORE --bop DIR` writes it; RESULTS default DIR/binpick_binpick-test.csv
"""
import csv
import json
import math
import sys

import numpy as np


def read_ply_vertices(path):
    with open(path) as f:
        n = 0
        for line in f:
            if line.startswith("element vertex"):
                n = int(line.split()[2])
            if line.strip() == "end_header":
                break
        return np.array([[float(v) for v in next(f).split()[:3]] for _ in range(n)])


def rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def symmetries(info):
    """The part's symmetry transforms (R, t [mm]), the identity first. A continuous symmetry is
    sampled finely enough that no vertex moves more than 1 % of the diameter between samples."""
    discrete = [(np.eye(3), np.zeros(3))]
    for m in info.get("symmetries_discrete", []):
        T = np.array(m, float).reshape(4, 4)
        discrete.append((T[:3, :3], T[:3, 3]))
    out = []
    continuous = info.get("symmetries_continuous", [])
    if not continuous:
        return discrete
    for c in continuous:
        # a vertex at most d/2 from the axis moves d sin(step/2) between samples: <= 0.01 d
        steps = math.ceil(math.pi / math.asin(0.01))
        offset = np.asarray(c.get("offset", [0, 0, 0]), float)
        for k in range(steps):
            R = rotation(c["axis"], 2 * math.pi * k / steps)
            for Rd, td in discrete:
                out.append((R @ Rd, R @ td + offset - R @ offset))
    return out


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if not args:
        sys.exit(__doc__)
    root = args[0]
    results = args[1] if len(args) > 1 else f"{root}/binpick_binpick-test.csv"
    scene = f"{root}/test/000000"
    infos = json.load(open(f"{root}/models/models_info.json"))
    gt = json.load(open(f"{scene}/scene_gt.json"))
    gt_info = json.load(open(f"{scene}/scene_gt_info.json"))
    cams = json.load(open(f"{scene}/scene_camera.json"))
    width = json.load(open(f"{root}/camera.json"))["width"]
    models = {}
    for obj, info in infos.items():
        models[int(obj)] = (read_ply_vertices(f"{root}/models/obj_{int(obj):06d}.ply"), info,
                            symmetries(info))
    estimates = {}
    with open(results) as f:
        for row in csv.DictReader(f):
            key = (row["im_id"], int(row["obj_id"]))
            R = np.array([float(v) for v in row["R"].split()]).reshape(3, 3)
            t = np.array([float(v) for v in row["t"].split()])
            estimates.setdefault(key, []).append((float(row["score"]), R, t))
    mssd_th = np.arange(0.05, 0.51, 0.05)
    mspd_th = np.arange(5, 51, 5) * width / 640.0
    hits_mssd = np.zeros(len(mssd_th))
    hits_mspd = np.zeros(len(mspd_th))
    targets = 0
    for im, instances in gt.items():
        K = np.array(cams[im]["cam_K"], float).reshape(3, 3)
        for obj in {g["obj_id"] for g in instances}:
            V, info, syms = models[obj]
            tgt = [(np.array(g["cam_R_m2c"]).reshape(3, 3), np.array(g["cam_t_m2c"]))
                   for g, i in zip(instances, gt_info[im])
                   if g["obj_id"] == obj and i["visib_fract"] >= 0.1]
            targets += len(tgt)
            ests = sorted(estimates.get((im, obj), []), key=lambda e: -e[0])[:len(tgt)]
            # errors[e][g]: the estimate's MSSD and MSPD against each target
            mssd = np.full((len(ests), len(tgt)), np.inf)
            mspd = np.full((len(ests), len(tgt)), np.inf)
            for a, (_, Re, te) in enumerate(ests):
                xe = V @ Re.T + te
                pe = xe @ K.T
                pe = pe[:, :2] / pe[:, 2:3]
                for b, (Rg, tg) in enumerate(tgt):
                    best_d = best_p = np.inf
                    for Rs, ts in syms:
                        xg = (V @ Rs.T + ts) @ Rg.T + tg
                        pg = xg @ K.T
                        pg = pg[:, :2] / pg[:, 2:3]
                        best_d = min(best_d, np.max(np.linalg.norm(xe - xg, axis=1)))
                        best_p = min(best_p, np.max(np.linalg.norm(pe - pg, axis=1)))
                    mssd[a, b], mspd[a, b] = best_d, best_p
            for errors, thresholds, hits, scale in ((mssd, mssd_th, hits_mssd, info["diameter"]),
                                                    (mspd, mspd_th, hits_mspd, 1.0)):
                for k, th in enumerate(thresholds):
                    taken = set()
                    for a in range(len(ests)):  # in score order
                        free = [(errors[a, b], b) for b in range(len(tgt)) if b not in taken]
                        if free:
                            e, b = min(free)
                            if e < th * scale:
                                taken.add(b)
                    hits[k] += len(taken)
    if targets == 0:
        sys.exit("bop_metrics: no target at least 10 % visible in " + root)
    ar_mssd = float(np.mean(hits_mssd / targets))
    ar_mspd = float(np.mean(hits_mspd / targets))
    out = {"targets": targets, "estimates": sum(len(v) for v in estimates.values()),
           "AR_MSSD": ar_mssd, "AR_MSPD": ar_mspd,
           "recall_MSSD": dict(zip([round(float(t), 2) for t in mssd_th],
                                   (hits_mssd / targets).round(4).tolist())),
           "recall_MSPD": dict(zip([round(float(t), 1) for t in mspd_th],
                                   (hits_mspd / targets).round(4).tolist()))}
    if "--json" in sys.argv:
        print(json.dumps(out))
    else:
        print(f"{targets} targets (at least 10 % visible), {out['estimates']} estimates")
        print(f"AR_MSSD {ar_mssd:.3f}   AR_MSPD {ar_mspd:.3f}")


if __name__ == "__main__":
    main()
