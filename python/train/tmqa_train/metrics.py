"""Performance of a quality metric against MOS, the way the field reports it.

Scores and MOS are both "distance-like" here: higher = more impairment (normalised MOS,
0 = imperceptible). A similarity score (PSNR, SSIM) is negated by the caller.

- plcc_logistic: PLCC after the 4-parameter logistic of VQEG,
      f(x) = (b1 - b2) / (1 + exp(-(x - b3) / |b4|)) + b2,   fitted by least squares;
- plcc_glm: PLCC after the authors' mapping, a binomial GLM with logit link fitted on the
  normalised MOS (a fraction in [0, 1]) by IRLS: mu = 1 / (1 + exp(-(a + b x)));
- srocc / krocc (tau-b) / rmse (after the logistic mapping);
- Krasula et al. 2016 (doi:10.1109/QoMEX.2016.7498936): for all pairs of stimuli, a pair is
  "different" when |MOS_i - MOS_j| > sqrt(CI_i^2 + CI_j^2) (a two-sample z-test at 95%, as
  CI = 1.96 sd / sqrt(n)), else "similar";
  AUC_DS: ROC area separating different from similar pairs by |score_i - score_j|;
  AUC_BW: over the different pairs, ROC area separating the signed differences
  score(worse) - score(better) from their negatives (Krasula's construction); CC_0 is the
  fraction of different pairs ordered correctly (ties count 1/2).
"""
import math

import numpy as np
from scipy.optimize import curve_fit
from scipy.stats import rankdata


def pearson(x, y) -> float:
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    xc, yc = x - x.mean(), y - y.mean()
    den = math.sqrt((xc * xc).sum() * (yc * yc).sum())
    return float((xc * yc).sum() / den) if den > 0 else float("nan")


def srocc(x, y) -> float:
    return pearson(rankdata(x), rankdata(y))


def krocc(x, y) -> float:
    """Kendall's tau-b, O(n^2) in blocks (n = a few thousand at most)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    conc = disc = tx = ty = 0.0
    for i in range(len(x) - 1):
        dx, dy = np.sign(x[i + 1:] - x[i]), np.sign(y[i + 1:] - y[i])
        p = dx * dy
        conc += (p > 0).sum()
        disc += (p < 0).sum()
        tx += ((dx == 0) & (dy != 0)).sum()
        ty += ((dy == 0) & (dx != 0)).sum()
    den = math.sqrt((conc + disc + tx) * (conc + disc + ty))
    return float((conc - disc) / den) if den > 0 else float("nan")


def logistic4(x, b1, b2, b3, b4):
    return (b1 - b2) / (1.0 + np.exp(-(x - b3) / abs(b4))) + b2


def fit_logistic4(x, y) -> np.ndarray:
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    p0 = [y.max(), y.min(), float(np.median(x)), float(x.std() or 1.0)]
    if pearson(x, y) < 0:
        p0[:2] = p0[1], p0[0]
    try:
        params, _ = curve_fit(logistic4, x, y, p0=p0, maxfev=20000)
    except RuntimeError:  # no convergence: fall back to the start point (reported as is)
        params = np.array(p0)
    return params


def fit_glm_logit(x, y, iters: int = 100, tol: float = 1e-12) -> np.ndarray:
    """Binomial GLM, logit link, y in [0, 1] (fractional response), by IRLS. Returns [a, b]."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    X = np.column_stack([np.ones_like(x), x])
    beta = np.zeros(2)
    mu = np.clip((y + 0.5) / 2.0, 1e-6, 1 - 1e-6)  # statsmodels' start value
    eta = np.log(mu / (1 - mu))
    for _ in range(iters):
        w = mu * (1 - mu)
        z = eta + (y - mu) / w
        new = np.linalg.solve(X.T @ (w[:, None] * X), X.T @ (w * z))
        eta = X @ new
        mu = 1.0 / (1.0 + np.exp(-eta))
        if np.max(np.abs(new - beta)) < tol:
            beta = new
            break
        beta = new
    return beta


def glm_predict(beta, x):
    return 1.0 / (1.0 + np.exp(-(beta[0] + beta[1] * np.asarray(x, np.float64))))


def auc(pos, neg) -> float:
    """ROC area = P(pos > neg) + P(pos == neg) / 2 (Mann-Whitney), via ranks."""
    pos, neg = np.asarray(pos, np.float64), np.asarray(neg, np.float64)
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    r = rankdata(np.concatenate([pos, neg]))
    return float((r[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def krasula(score, mos, ci) -> dict:
    score, mos, ci = (np.asarray(a, np.float64) for a in (score, mos, ci))
    i, j = np.triu_indices(len(mos), k=1)
    dmos, dscore = mos[i] - mos[j], score[i] - score[j]
    different = np.abs(dmos) > np.sqrt(ci[i] ** 2 + ci[j] ** 2)
    auc_ds = auc(np.abs(dscore[different]), np.abs(dscore[~different]))
    # orient each different pair as score(worse) - score(better); worse = higher MOS
    signed = np.where(dmos[different] > 0, dscore[different], -dscore[different])
    auc_bw = auc(signed, -signed)
    cc0 = float(((signed > 0).sum() + 0.5 * (signed == 0).sum()) / max(len(signed), 1))
    return {"AUC_DS": auc_ds, "AUC_BW": auc_bw, "CC0": cc0,
            "pairs_different": int(different.sum()), "pairs_similar": int((~different).sum())}


def report(score, mos, ci=None) -> dict:
    """All the numbers for one set of stimuli."""
    score, mos = np.asarray(score, np.float64), np.asarray(mos, np.float64)
    b = fit_logistic4(score, mos)
    mapped = logistic4(score, *b)
    beta = fit_glm_logit(score, mos)
    out = {"n": int(len(score)),
           "PLCC_logistic": pearson(mapped, mos),
           "PLCC_glm": pearson(glm_predict(beta, score), mos),
           "PLCC_raw": pearson(score, mos),
           "SROCC": srocc(score, mos),
           "KROCC": krocc(score, mos),
           "RMSE": float(np.sqrt(np.mean((mapped - mos) ** 2))),
           "logistic_params": [float(v) for v in b],
           "glm_params": [float(v) for v in beta]}
    if ci is not None and np.all(np.isfinite(ci)):
        out.update(krasula(score, mos, ci))
    return out
