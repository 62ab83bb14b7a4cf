#!/usr/bin/env python3
"""Recompute metrics.json from predictions.csv with pandas + scikit-learn, no code of ours.

Usage: python3 tests/interop/predictions_check.py REPORT_DIR
REPORT_DIR is what `corridor eval --out` (or a `corridor cv` fold's report/) wrote. For every test
set of metrics.json: n, the CNN's R² / MAE / RMSE, TVS's NIL rate and reasons, TVS and the CNN on
the images TVS answered, TVS with NIL = straight, and the x_v pixel errors, each also with
TVS's partial answers taken as given (the `*_with_partial` fields, from the `_partial` columns);
on the unreliable split, the image count and TVS's NIL and partial rates; for a heatmap run, the
heat centroid's x_v errors, the spread's medians and ROC AUC and its risk-coverage table. Prints one JSON line; exits non-zero on any mismatch.
"""
import json
import math
import os
import sys

import numpy as np
import pandas as pd
from sklearn.metrics import mean_absolute_error, mean_squared_error, r2_score, roc_auc_score


def close(a, b, what):
    if a is None or b is None:
        assert a is None and b is None, (what, a, b)
        return
    assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), (what, a, b)


def regression(truth, pred):
    """R² (None for a constant truth, as metrics.json has it), MAE, RMSE, n."""
    r2 = None if np.ptp(truth) == 0 else float(r2_score(truth, pred))
    return {
        "n": len(truth),
        "r2": r2,
        "mae": float(mean_absolute_error(truth, pred)),
        "rmse": math.sqrt(mean_squared_error(truth, pred)),
    }


def check_regression(got, want, what):
    assert got["n"] == want["n"], (what, got["n"], want["n"])
    for k in ("r2", "mae", "rmse"):
        close(got[k], want[k], f"{what}.{k}")


def mean_or_none(s):
    return None if len(s) == 0 else float(s.mean())


def main(report):
    p = pd.read_csv(os.path.join(report, "predictions.csv"), keep_default_na=False, na_values=[""])
    # A report written before the attention's columns existed: they are empty (as Rust reads it).
    for col in ("attention_u_px", "attention_v_px", "attention_spread"):
        if col not in p:
            p[col] = np.nan
    with open(os.path.join(report, "metrics.json")) as f:
        m = json.load(f)
    checked = []
    for t in m["test_sets"]:
        d = p[(p["split"] == "test") & (p["noise"] == t["noise"]) & p["omega_true"].notna()]
        assert len(d) == t["n_images"], (t["noise"], len(d), t["n_images"])
        check_regression(regression(d["omega_true"], d["omega_cnn"]), t["cnn"], f"{t['noise']}.cnn")

        tvs = t["tvs"]
        answered = d[d["omega_tvs"].notna()]
        nil = d[d["omega_tvs"].isna()]
        close(len(nil) / len(d), tvs["nil_rate"], f"{t['noise']}.tvs.nil_rate")
        only_nil = d[d["tvs_status"] == "nil"]
        assert only_nil["tvs_reason"].value_counts().to_dict() == tvs["nil_reasons"], (only_nil["tvs_reason"], tvs)
        if len(answered):
            a = answered
            check_regression(regression(a["omega_true"], a["omega_tvs"]), tvs["answered"], "tvs.answered")
            check_regression(regression(a["omega_true"], a["omega_cnn"]), tvs["cnn_on_answered"], "cnn_on_answered")
        else:
            assert tvs["answered"] is None and tvs["cnn_on_answered"] is None
        straight = regression(d["omega_true"], d["omega_tvs"].fillna(0.0))["r2"]
        close(straight, tvs["r2_nil_as_straight"], "r2_nil_as_straight")

        # Scored the second way: a partial answer (VP only, θ_v = 0) taken as given.
        status = d["tvs_status"].value_counts().to_dict()
        counts = (status.get("ok", 0), status.get("partial", 0), status.get("nil", 0))
        assert counts == (tvs["n_ok"], tvs["n_partial"], tvs["n_nil"]), (counts, tvs)
        part = d[d["tvs_status"] == "partial"]
        assert part["tvs_reason"].value_counts().to_dict() == tvs["partial_reasons"], (part["tvs_reason"], tvs)
        assert part["omega_tvs_partial"].notna().all() and part["omega_tvs"].isna().all()
        assert d[d["tvs_status"] != "partial"]["omega_tvs_partial"].isna().all()
        given = d["omega_tvs"].fillna(d["omega_tvs_partial"])
        with_p = d[given.notna()]
        if len(with_p):
            gp = given[given.notna()]
            check_regression(regression(with_p["omega_true"], gp), tvs["answered_with_partial"], "tvs.with_partial")
            check_regression(
                regression(with_p["omega_true"], with_p["omega_cnn"]),
                tvs["cnn_on_answered_with_partial"],
                "cnn_on_answered_with_partial",
            )
        else:
            assert tvs["answered_with_partial"] is None and tvs["cnn_on_answered_with_partial"] is None
        close(
            regression(d["omega_true"], given.fillna(0.0))["r2"],
            tvs["r2_nil_as_straight_with_partial"],
            "r2_nil_as_straight_with_partial",
        )

        x = t["x_v"]
        both = d[d["x_v_true_px"].notna() & d["x_v_cnn_px"].notna()]
        cnn_err = (both["x_v_cnn_px"] - both["x_v_true_px"]).abs()
        assert len(cnn_err) == x["n"], (len(cnn_err), x["n"])
        close(mean_or_none(cnn_err), x["cnn_mae_px"], "x_v.cnn_mae_px")
        close(None if len(cnn_err) == 0 else float(np.median(cnn_err)), x["cnn_median_px"], "x_v.cnn_median_px")
        tv = d[d["x_v_tvs_px"].notna() & d["x_v_true_px"].notna()]
        tvs_err = (tv["x_v_tvs_px"] - tv["x_v_true_px"]).abs()
        close(mean_or_none(tvs_err), x["tvs_mae_px"], "x_v.tvs_mae_px")
        close(None if len(tvs_err) == 0 else float(np.median(tvs_err)), x["tvs_median_px"], "x_v.tvs_median_px")
        u_p = d["x_v_tvs_px"].fillna(d["x_v_tvs_partial_px"])
        tp = d[u_p.notna() & d["x_v_true_px"].notna()]
        close(mean_or_none((u_p[tp.index] - tp["x_v_true_px"]).abs()), x["tvs_mae_px_with_partial"], "x_v.with_partial")
        same = tv[tv["x_v_cnn_px"].notna()]
        close(mean_or_none((same["x_v_cnn_px"] - same["x_v_true_px"]).abs()), x["cnn_mae_px_on_tvs_answered"], "x_v.same")
        # A heatmap run's heat centroid u, the point its ω was read from (empty for other runs).
        at = d[d["attention_u_px"].notna() & d["x_v_true_px"].notna()]
        at_err = (at["attention_u_px"] - at["x_v_true_px"]).abs()
        close(mean_or_none(at_err), x.get("attention_mae_px"), "x_v.attention_mae_px")
        close(None if len(at_err) == 0 else float(np.median(at_err)), x.get("attention_median_px"), "x_v.attention_median")
        froms = set(d["x_v_true_from"].dropna())
        if froms:
            assert froms == {x["ground_truth"]}, (froms, x["ground_truth"])
        checked.append({"noise": t["noise"], "n": len(d), "r2": t["cnn"]["r2"]})

    u = m.get("unreliable")
    if u is not None:
        d = p[p["split"] == "unreliable"]
        assert len(d) == u["n_images"], (len(d), u["n_images"])
        close(float(d["omega_tvs"].isna().mean()), u["tvs_nil_rate"], "unreliable.tvs_nil_rate")
        close(float((d["tvs_status"] == "partial").mean()), u["tvs_partial_rate"], "unreliable.tvs_partial_rate")
    # The attention spread as a flag for "VP out of view": clean test images against clean
    # unreliable ones, by scikit-learn's ROC AUC.
    a = m.get("attention")
    spread = p[p["attention_spread"].notna() & (p["noise"] == "clean")]
    if a is None:
        assert p["attention_spread"].isna().all()
    else:
        rel = spread[(spread["split"] == "test") & spread["omega_true"].notna()]["attention_spread"]
        unr = spread[spread["split"] == "unreliable"]["attention_spread"]
        assert (len(rel), len(unr)) == (a["n_reliable"], a["n_unreliable"]), (len(rel), len(unr), a)
        close(None if len(rel) == 0 else float(np.median(rel)), a["spread_median_reliable"], "spread_median_reliable")
        close(None if len(unr) == 0 else float(np.median(unr)), a["spread_median_unreliable"], "spread_median_unrel")
        auc = None
        if len(rel) and len(unr):
            auc = float(roc_auc_score([0] * len(rel) + [1] * len(unr), list(rel) + list(unr)))
        close(auc, a["spread_auc"], "attention.spread_auc")
        # Risk against coverage: the narrowest-spread share of the clean test images.
        ranked = spread.loc[rel.index].sort_values(["attention_spread", "file_name"])
        assert len(a["coverage"]) == (4 if len(ranked) else 0), a["coverage"]
        for c in a["coverage"]:
            kept = ranked.head(min(max(math.ceil(c["keep"] * len(ranked)), 1), len(ranked)))
            assert len(kept) == c["n"], (len(kept), c)
            close(float(kept["attention_spread"].max()), c["max_spread"], "coverage.max_spread")
            got = regression(kept["omega_true"], kept["omega_cnn"])
            close(got["r2"], c["cnn_r2"], "coverage.cnn_r2")
            close(got["mae"], c["cnn_mae"], "coverage.cnn_mae")
    print(json.dumps({"rows": len(p), "test_sets": checked}))


if __name__ == "__main__":
    main(sys.argv[1])
