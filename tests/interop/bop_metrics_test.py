#!/usr/bin/env python3
"""scripts/bop_metrics.py and `binpick bop-eval` (given its path as the argument) on an analytic
BOP folder: a 100-mm box seen twice, and a cylinder
symmetric about z. Exact estimates score 1; an estimate 25 mm off (0.25 of a diameter of about
173 mm, so recalled from the threshold 0.15 on) scores its share of the thresholds; a cylinder
estimate turned about its axis is exact modulo the symmetry; a missing estimate is a miss."""
import json
import math
import os
import subprocess
import sys
import tempfile

here = os.path.dirname(os.path.abspath(__file__))
script = os.path.join(here, "..", "..", "scripts", "bop_metrics.py")


def ply(path, vertices):
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\n"
                "property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
                "end_header\n" % len(vertices))
        for v in vertices:
            f.write("%g %g %g\n" % tuple(v))


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return [c, -s, 0, s, c, 0, 0, 0, 1]


with tempfile.TemporaryDirectory() as d:
    os.makedirs(f"{d}/models")
    os.makedirs(f"{d}/test/000000")
    box = [(x, y, z) for x in (-50, 50) for y in (-50, 50) for z in (-50, 50)]
    ring = [(40 * math.cos(a), 40 * math.sin(a), z) for a in [k * math.pi / 8 for k in range(16)]
            for z in (-10, 10)]
    ply(f"{d}/models/obj_000001.ply", box)
    ply(f"{d}/models/obj_000002.ply", ring)
    diameter_box = math.sqrt(3) * 100
    json.dump({"1": {"diameter": diameter_box},
               "2": {"diameter": math.hypot(80, 20),
                     "symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]}},
              open(f"{d}/models/models_info.json", "w"))
    json.dump({"width": 640}, open(f"{d}/camera.json", "w"))
    I = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    K = [500, 0, 320, 0, 500, 240, 0, 0, 1]
    gt = {"1": [{"cam_R_m2c": I, "cam_t_m2c": [0, 0, 600], "obj_id": 1},
                {"cam_R_m2c": I, "cam_t_m2c": [150, 0, 600], "obj_id": 1},
                {"cam_R_m2c": I, "cam_t_m2c": [-150, 0, 600], "obj_id": 2},
                {"cam_R_m2c": I, "cam_t_m2c": [0, 150, 600], "obj_id": 2}]}
    info = {"1": [{"visib_fract": 0.9}, {"visib_fract": 0.5}, {"visib_fract": 0.8},
                  {"visib_fract": 0.05}]}  # the last is no target: 5 % visible
    json.dump(gt, open(f"{d}/test/000000/scene_gt.json", "w"))
    json.dump(info, open(f"{d}/test/000000/scene_gt_info.json", "w"))
    json.dump({"1": {"cam_K": K}}, open(f"{d}/test/000000/scene_camera.json", "w"))

    def run(rows):
        with open(f"{d}/r.csv", "w") as f:
            f.write("scene_id,im_id,obj_id,score,R,t,time\n")
            for obj, score, R, t in rows:
                f.write("0,1,%d,%g,%s,%s,-1\n" % (obj, score, " ".join(map(str, R)),
                                                  " ".join(map(str, t))))
        out = subprocess.run([sys.executable, script, d, f"{d}/r.csv", "--json"],
                             capture_output=True, text=True, check=True)
        py = json.loads(out.stdout)
        if len(sys.argv) > 1:  # binpick's own implementation must score the same
            cpp = json.loads(subprocess.run([sys.argv[1], "bop-eval", d, "--results", f"{d}/r.csv",
                                             "--json"], capture_output=True, text=True,
                                            check=True).stdout)
            assert cpp["targets"] == py["targets"], (cpp, py)
            assert abs(cpp["AR_MSSD"] - py["AR_MSSD"]) < 1e-12, (cpp, py)
            assert abs(cpp["AR_MSPD"] - py["AR_MSPD"]) < 1e-12, (cpp, py)
            for k, e in enumerate(cpp["mssd"]):
                assert abs(e["recalled"] / cpp["targets"] - list(py["recall_MSSD"].values())[k]) < 1e-4
        return py

    exact = run([(1, 0.9, I, [0, 0, 600]), (1, 0.8, I, [150, 0, 600]),
                 (2, 0.7, rz(1.234), [-150, 0, 600])])  # turned about its axis: still exact
    assert exact["targets"] == 3, exact
    assert abs(exact["AR_MSSD"] - 1) < 1e-9 and abs(exact["AR_MSPD"] - 1) < 1e-9, exact
    off = run([(1, 0.9, I, [0, 0, 600]), (1, 0.8, I, [150 + 25, 0, 600]),
               (2, 0.7, I, [-150, 0, 600])])
    # the shifted box: MSSD 25 mm = 0.144 d, recalled at 0.15 … 0.50 (8 of 10 thresholds)
    assert abs(off["recall_MSSD"]["0.1"] - 2 / 3) < 1e-3, off
    assert abs(off["recall_MSSD"]["0.15"] - 1) < 1e-3, off
    assert abs(off["AR_MSSD"] - (2 + 8 / 10) / 3) < 1e-9, off
    # MSPD: 25 mm at 600 mm and f = 500 px is 20.8 px, recalled from 25 px on (6 of 10)
    assert abs(off["AR_MSPD"] - (2 + 6 / 10) / 3) < 1e-9, off
    missing = run([(1, 0.9, I, [0, 0, 600])])
    assert abs(missing["AR_MSSD"] - 1 / 3) < 1e-9, missing
    # estimates beyond the targets' count are dropped, the lowest score first
    extra = run([(1, 0.1, I, [500, 500, 600]), (1, 0.9, I, [0, 0, 600]), (1, 0.8, I, [150, 0, 600])])
    assert abs(extra["recall_MSSD"]["0.5"] - 2 / 3) < 1e-3, extra
print("bop_metrics: every analytic case scores as defined" +
      (", and binpick bop-eval scores each the same" if len(sys.argv) > 1 else ""))
