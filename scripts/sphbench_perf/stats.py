"""The statistics of a speed comparison: U test, Hodges-Lehmann ratio with its interval, verdict.

Samples are times (seconds per step of a matrix cell, seconds per iteration of a micro-benchmark):
lower is faster. A ratio is NEW / BASE, so a ratio above 1 is a slowdown.

- Test: the Mann-Whitney U test, two-sided, scipy.stats.mannwhitneyu (Debian's python3-scipy) with
  method "auto": exact when both samples are small (< 8) and untied, else the normal approximation
  with tie correction and continuity correction.
- Effect: the ratio of the medians, median(NEW) / median(BASE).
- Interval: the Hodges-Lehmann estimate of the shift of log time and its distribution-free
  confidence interval (Moses 1965: order statistics of all m*n pairwise differences
  log(new_j) - log(base_i), at the U test's normal-approximation critical value), exponentiated
  into a ratio. It excludes 1 roughly when the test is significant at 1 - level.
- Verdict: `slower` when p < alpha and ratio > 1 + threshold; `faster` when p < alpha and
  ratio < 1 / (1 + threshold); else `same`. Both are needed: with enough samples a 1% drift of
  a shared machine is significant, and without the test one noisy sample reads as a change.
"""
import math

import numpy as np
from scipy import stats as sps

ALPHA = 0.01        # significance level of the U test
# Smallest relative change of the median that counts. At 5%, two builds of the same code read
# `slower` in 2 of 42 benchmarks on the loaded 2-core machine (ratios 1.05 and 1.07, p 0.006;
# 2026-12-18, 36de3f6 against 7ead8b0, micro-benchmark repetitions 3 to a process). On synthetic
# log-normal samples of 9 (tests/test_perf_compare.py), 8% reads a 15% shift `slower` 1000 of
# 1000 times at 3% noise and 974 at 5%, and the same distribution `same` 1000 of 1000 at 5%;
# 10% dropped the 5%-noise detection to 930.
THRESHOLD = 0.08
LEVEL = 0.95        # confidence level of the interval
MIN_SAMPLES = 9     # Google Benchmark's compare.py warns below 9 repetitions too


def u_test(base, new):
    """Two-sided Mann-Whitney U test: (U of BASE, p). p is 1 when a sample has no spread at all
    in common (all values equal), as the test then says nothing."""
    base, new = np.asarray(base, float), np.asarray(new, float)
    if len(base) == 0 or len(new) == 0:
        raise ValueError("u_test: an empty sample")
    if np.all(base == base[0]) and np.all(new == base[0]):
        return float(len(base) * len(new)) / 2, 1.0
    r = sps.mannwhitneyu(base, new, alternative="two-sided", method="auto")
    return float(r.statistic), float(r.pvalue)


def hodges_lehmann_ratio(base, new, level=LEVEL):
    """(estimate, low, high) of the ratio NEW/BASE: exp of the Hodges-Lehmann shift of log
    time and of its Moses confidence interval at `level`."""
    lb, ln = np.log(np.asarray(base, float)), np.log(np.asarray(new, float))
    m, n = len(lb), len(ln)
    d = np.sort((ln[None, :] - lb[:, None]).ravel())
    z = sps.norm.ppf(0.5 + level / 2)
    k = int(math.floor(m * n / 2 - z * math.sqrt(m * n * (m + n + 1) / 12)))
    k = max(k, 0)
    low, high = d[k], d[m * n - 1 - k]
    return float(math.exp(np.median(d))), float(math.exp(low)), float(math.exp(high))


def verdict(ratio, p, alpha=ALPHA, threshold=THRESHOLD):
    """`slower`, `faster` or `same` (see the module's docstring)."""
    if p < alpha and ratio > 1 + threshold:
        return "slower"
    if p < alpha and ratio < 1 / (1 + threshold):
        return "faster"
    return "same"


def compare_samples(base, new, alpha=ALPHA, threshold=THRESHOLD, level=LEVEL):
    """Everything the comparison reports for one benchmark's two samples of times."""
    base, new = [float(x) for x in base], [float(x) for x in new]
    bm, nm = float(np.median(base)), float(np.median(new))
    ratio = nm / bm
    u, p = u_test(base, new)
    hl, low, high = hodges_lehmann_ratio(base, new, level)
    return {"n_base": len(base), "n_new": len(new), "base_median": bm, "new_median": nm,
            "ratio": ratio, "hl_ratio": hl, "ci": [low, high], "u": u, "p": p,
            "verdict": verdict(ratio, p, alpha, threshold)}


def spread(values):
    """(median, low quartile, high quartile) of a sample."""
    q = np.percentile(np.asarray(values, float), [50, 25, 75])
    return float(q[0]), float(q[1]), float(q[2])
