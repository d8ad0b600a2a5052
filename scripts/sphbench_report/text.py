"""Statistics and text output shared by the sections: mean ± std, numbers, Markdown, CSV, files."""
import math
import os
import re
import sys


# A spread of at most this much relative to the mean is rounding, and shown (and written) as 0.
# The results store doubles at full precision, so repeats that agree give the very same double
# v; their mean, computed as fsum / n, is v rounded twice, within eps |v| of it (eps the double's
# relative precision, 2.2e-16), and so the computed standard deviation of n equal values is at
# most sqrt(n / (n - 1)) eps |m| <= sqrt(2) eps |m|. Four eps is above that bound and far below
# any spread that runs which differ at all make (the paper tables' repeats, a 1% jitter apart,
# differ per window by 0.4-45% in density error); Table 2 showed 0.0009403 ± 1.3e-19 before.
ROUNDING_SPREAD = 4 * sys.float_info.epsilon


def mean_std(values):
    """(mean, sample standard deviation or None, n) of a list of floats; the deviation is 0 when
    it is at rounding level (ROUNDING_SPREAD) relative to the mean."""
    n = len(values)
    if n == 0:
        return None, None, 0
    if n == 1:
        return values[0], None, 1
    m = math.fsum(values) / n
    s = math.sqrt(math.fsum((v - m) ** 2 for v in values) / (n - 1))
    if s <= ROUNDING_SPREAD * abs(m):
        s = 0.0
    return m, s, n


def fmt(v, digits=4):
    """v rounded to `digits` significant digits, without an exponent between 1e-4 and 1e6."""
    if v is None:
        return "–"
    if v == 0:
        return "0"
    if not (1e-4 <= abs(v) < 1e6):
        return format(v, f".{digits}g")
    decimals = digits - 1 - math.floor(math.log10(abs(v)))
    r = round(v, decimals)
    return f"{r:.{decimals}f}" if decimals > 0 else str(int(r))


def fmt_ms(m, s, digits=4):
    """"mean ± std" (the std to 2 digits), the mean alone without a std, – without a mean."""
    if m is None:
        return "–"
    return fmt(m, digits) + ("" if s is None else " ± " + fmt(s, 2))


def csv_number(v):
    """A number at full precision for CSV (repr), empty for none."""
    return "" if v is None else repr(float(v))


def md_escape(text):
    """Text safe in a Markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def slug(text):
    """Text as a file name part."""
    s = re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_")
    return s[:80] or "cells"


def write(path, text):
    """Writes a text file atomically (a temporary file, then a rename)."""
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)
