#!/usr/bin/env python3
"""Confident learning's prune-by-noise-rate rule (Northcutt, Jiang and Chuang, "Confident
Learning: Estimating Uncertainty in Dataset Labels", JAIR 70, 2021, sections 3.1-3.2 and 4.2,
as cleanlab's find_label_issues(filter_by="prune_by_noise_rate") applies it), written here from
the paper with numpy alone, on the out-of-fold probabilities `binpick suspects --json --top 0
--evaluate` prints. It sees only those probabilities and the labels; the true labels in the
same file are read only to count what each order finds.

Prints one JSON object: for confident learning's order (its label issues ranked by
self-confidence, then every other trial by self-confidence) and for binpick's suspect order,
the wrong labels among the first k (k = the number of wrong labels) and among the first 10 %.

Usage: confident_learning.py SUSPECTS.json
"""
import json
import math
import sys

import numpy as np


def label_issues(labels, probs):
    """Indices of the label issues by prune by noise rate; labels in {0, 1}, probs (n, 2)."""
    n, k = probs.shape
    # per-class thresholds: the mean self-confidence of each class's examples (eq. 2)
    thresholds = np.array([probs[labels == j, j].mean() for j in range(k)])
    # the confident joint (eq. 1): an example counts for the class it is confidently in, the
    # likeliest of those at or above their threshold
    joint = np.zeros((k, k))
    confident = probs >= thresholds - 1e-6 * thresholds
    for i in range(n):
        cands = np.flatnonzero(confident[i])
        if cands.size == 0:
            continue
        j = cands[np.argmax(probs[i, cands])]
        joint[labels[i], j] += 1
    # calibrated to the label counts (eq. 3)
    counts = np.bincount(labels, minlength=k).astype(float)
    rows = joint.sum(axis=1, keepdims=True)
    rows[rows == 0] = 1
    calibrated = joint / rows * counts[:, None]
    issues = set()
    # prune by noise rate: for each off-diagonal (given i, true j), the round(C[i][j]) examples
    # given i with the largest margin p_j - p_i
    for i in range(k):
        given = np.flatnonzero(labels == i)
        for j in range(k):
            if i == j:
                continue
            m = int(round(calibrated[i, j]))
            if m <= 0:
                continue
            margin = probs[given, j] - probs[given, i]
            order = given[np.argsort(-margin, kind="stable")]
            issues.update(order[:m].tolist())
    return sorted(issues)


def found(order, wrong):
    k = int(wrong.sum())
    tenth = math.ceil(len(order) / 10)
    w = wrong[order]
    return {"wrong": k, "queue": len(order), "in_top_k": int(w[:k].sum()),
            "top_10_size": tenth, "in_top_10": int(w[:tenth].sum())}


def main():
    data = json.load(open(sys.argv[1]))
    rows = data["suspects"]
    if any(r.get("true_label") is None for r in rows):
        sys.exit("confident_learning.py: run binpick suspects with --top 0 --evaluate")
    labels = np.array([1 if r["label"] == "success" else 0 for r in rows])
    p = np.clip(np.array([r["p_success"] for r in rows]), 1e-6, 1 - 1e-6)
    probs = np.stack([1 - p, p], axis=1)
    wrong = np.array([r["label"] != r["true_label"] for r in rows])
    issues = label_issues(labels, probs)
    self_conf = probs[np.arange(len(rows)), labels]
    is_issue = np.zeros(len(rows), dtype=bool)
    is_issue[issues] = True
    # issues first, each group by self-confidence (lowest first), ties by the file's order
    cl_order = np.lexsort((np.arange(len(rows)), self_conf, ~is_issue))
    out = {"store": data["store"], "kind": data["kind"], "trials": len(rows),
           "cl_issues": len(issues),
           "cl_issues_wrong": int(wrong[issues].sum()) if issues else 0,
           "confident_learning": found(cl_order, wrong),
           "suspect": found(np.arange(len(rows)), wrong)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
