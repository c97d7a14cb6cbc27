"""Path points rendered straight to JSON text by a compiled loop.

A 30-vehicle response holds 30 x 9 x 25 path points of six numbers each; rounding them and
building 6,750 Python dicts for orjson would be CPU that every request pays, the reused
answers between ticks too. This writes the same text (``[{"t":0.2,"x":...,"rho":...},...]``
per path) from the (P, F, 6) array in one compiled pass, two digits per division, and the
response embeds each path as an ``orjson.Fragment``.

Numbers are written in fixed point with ``DECIMALS`` digits, trailing zeros trimmed (at
least one kept, so every number reads as a float): the decimal string of n / 10^6 with
n = rint(v * 10^6), which parses to the very float ``np.round(v, 6)`` gives. Values too
large for that (|v| >= 1e12) or not finite are refused (ValueError): the caller's inputs
are finite world coordinates, so that would be a bug, not data.
"""

from __future__ import annotations

import numpy as np
import orjson
from numba import njit

# 1e-6 (m, s, or unitless rho): far below any prediction's sigma, and ~10 digits instead
# of a float's 17, so a 30-vehicle response is ~0.65 MB instead of ~1 MB (and t reads 0.6,
# not 0.6000000000000001)
DECIMALS = 6
POINT_KEYS = ("t", "x", "y", "sigma_x", "sigma_y", "rho")
_SCALE = 10**DECIMALS
_LIMIT = 1e12  # |v| * 10^6 stays well inside int64 and float64's exact integers
# The fixed text before each of a point's six numbers ({"t":  ,"x":  ...  ,"rho":), back to
# back in one array; point c's prefix is _PREFIX_TEXT[_PREFIX_AT[c]:_PREFIX_AT[c + 1]]
_PREFIXES = tuple(("{" if i == 0 else ",") + f'"{k}":' for i, k in enumerate(POINT_KEYS))
_PREFIX_TEXT = np.frombuffer("".join(_PREFIXES).encode(), dtype=np.uint8)
_PREFIX_AT = np.cumsum([0, *(len(p) for p in _PREFIXES)]).astype(np.int64)
# longest number: sign, 13 integer digits, point, 6 decimals; plus prefixes and brackets
_MAX_POINT_BYTES = len(_PREFIX_TEXT) + 6 * (1 + 13 + 1 + DECIMALS) + 2
if DECIMALS != 6:
    raise ImportError("_write_number writes the decimals as three digit pairs")


# "00" .. "99": two digits per division (the digit loops were most of the time)
_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), dtype=np.uint8)


@njit(cache=True, nogil=True)
def _digits(value: int) -> int:
    """Decimal digits of a non-negative int64 below 10^13 (at least 1); the common widths
    of metres and seconds by comparison, without a loop."""
    if value < 10:
        return 1
    if value < 100:
        return 2
    if value < 1000:
        return 3
    if value < 10000:
        return 4
    if value < 100000:
        return 5
    width = 6
    while width < 13 and value >= 10**width:
        width += 1
    return width


@njit(cache=True, nogil=True)
def _write_number(out: np.ndarray, pos: int, value: float, pairs: np.ndarray) -> int:
    """Write ``value`` at out[pos:], return the new end (see the module docstring)."""
    n = np.int64(np.rint(value * _SCALE))
    if n < 0:
        out[pos] = 45  # '-'
        pos += 1
        n = -n
    whole = n // _SCALE
    frac = n - whole * _SCALE
    end = pos + _digits(whole)
    at, rest = end, whole  # the integer part, two digits per division from its end
    while at - pos >= 2:
        q = rest // 100
        r = 2 * (rest - 100 * q)
        out[at - 2] = pairs[r]
        out[at - 1] = pairs[r + 1]
        at -= 2
        rest = q
    if at > pos:
        out[at - 1] = 48 + rest
    out[end] = 46  # '.'
    first = end + 1  # the six decimals as three pairs, then trailing zeros trimmed
    hi = frac // 10000
    mid = (frac - 10000 * hi) // 100
    lo = frac - 10000 * hi - 100 * mid
    for i, pair in enumerate((hi, mid, lo)):
        out[first + 2 * i] = pairs[2 * pair]
        out[first + 2 * i + 1] = pairs[2 * pair + 1]
    stop = first + DECIMALS
    while stop > first + 1 and out[stop - 1] == 48:  # trailing zeros, one digit kept
        stop -= 1
    return stop


@njit(cache=True, nogil=True)
def _render(
    table: np.ndarray,
    prefix_text: np.ndarray,
    prefix_at: np.ndarray,
    pairs: np.ndarray,
    out: np.ndarray,
    ends: np.ndarray,
) -> None:
    """table (P, F, 6) -> out holds P JSON arrays back to back; ends (P,) their ends."""
    pos = 0
    for p in range(table.shape[0]):
        out[pos] = 91  # '['
        pos += 1
        for f in range(table.shape[1]):
            if f > 0:
                out[pos] = 44  # ','
                pos += 1
            for c in range(6):
                for j in range(prefix_at[c], prefix_at[c + 1]):
                    out[pos] = prefix_text[j]
                    pos += 1
                pos = _write_number(out, pos, table[p, f, c], pairs)
            out[pos] = 125  # '}'
            pos += 1
        out[pos] = 93  # ']'
        pos += 1
        ends[p] = pos


def render_paths(table: np.ndarray) -> list[orjson.Fragment]:
    """(P, F, 6) [t, x, y, sigma_x, sigma_y, rho] rows -> P path arrays as JSON fragments."""
    values = np.ascontiguousarray(table, dtype=np.float64)
    if values.ndim != 3 or values.shape[2] != len(POINT_KEYS):
        raise ValueError(f"expected a (P, F, {len(POINT_KEYS)}) table, got {values.shape}")
    # a backstop: the predictor already refuses model outputs beyond 1e9 (422), and the
    # schema bounds world coordinates; a value past this would overflow the int64 digits
    if not np.isfinite(values).all() or (np.abs(values) >= _LIMIT).any():
        raise ValueError("path values must be finite and below 1e12 in magnitude")
    paths, steps = values.shape[0], values.shape[1]
    if paths == 0:
        return []
    out = np.empty(paths * (steps * _MAX_POINT_BYTES + 2), dtype=np.uint8)
    ends = np.empty(paths, dtype=np.int64)
    _render(values, _PREFIX_TEXT, _PREFIX_AT, _PAIRS, out, ends)
    text = out[: ends[-1]].tobytes()
    starts = [0, *ends[:-1].tolist()]
    return [orjson.Fragment(text[a:b]) for a, b in zip(starts, ends.tolist(), strict=True)]


def compile_renderer() -> None:
    """Compile (or load from numba's on-disk cache) the loop before the first request."""
    render_paths(np.zeros((1, 2, len(POINT_KEYS))))
