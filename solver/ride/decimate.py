"""Min–max decimation of a history table: fewer rows, every extreme kept.

A ride is integrated at steps of h; its history is recorded at every step (full rate). Sampling
every N-th step would drop what happens between samples — an impact lasts a few steps, so a
sampled slipper force missed its peak by 20 % on the thesis baseline. Decimated instead:

- row 0 (the initial state) is kept as it is;
- the following rows are cut into buckets of ``every`` consecutive steps (the last may be shorter);
- each bucket becomes two rows: in every column, the bucket's minimum and its maximum, in the
  order they occurred (a bucket of one row stays one row).

So every column's largest and smallest values over the decimated table are those of the full
history, bit for bit, and a line drawn through the rows passes through every extreme. A
monotonic column (t, X̄) becomes its bucket's first and last value. The price: within a row,
columns may come from different steps of the bucket, so a value's time is known to within the
bucket, ``every·h``, and quantities derived from several columns must be formed at full rate
and decimated afterwards (``envelope`` of the derived column), never from decimated rows.

``extreme_rows`` is the other way to keep every extreme, for a few columns (a chart's): the rows,
whole, at which any column reaches its bucket's minimum or maximum — each value at its own time.
"""

from __future__ import annotations

import math

import numpy as np


def envelope(table: np.ndarray, every: int) -> np.ndarray:
    """(rows, columns) → the min–max decimated table (``every`` ≤ 1: a copy at full rate)."""
    table = np.asarray(table)
    one_d = table.ndim == 1
    if one_d:
        table = table[:, None]
    if every <= 1 or len(table) <= 2:
        out = table.copy()
    else:
        body = table[1:]
        whole = len(body) // every
        parts = [table[:1]]
        if whole:
            parts.append(_bucket_extremes(body[: whole * every].reshape(whole, every, -1)))
        rest = body[whole * every :]
        if len(rest) == 1:
            parts.append(rest)
        elif len(rest) > 1:
            parts.append(_bucket_extremes(rest[None]))
        out = np.concatenate(parts)
    return out[:, 0] if one_d else out


def _bucket_extremes(buckets: np.ndarray) -> np.ndarray:
    """(B, e, c) buckets → (2B, c): per bucket and column, the first-occurring extreme, then the other."""
    lo, hi = buckets.argmin(axis=1), buckets.argmax(axis=1)
    v_lo = np.take_along_axis(buckets, lo[:, None, :], axis=1)[:, 0]
    v_hi = np.take_along_axis(buckets, hi[:, None, :], axis=1)[:, 0]
    low_first = lo <= hi
    first = np.where(low_first, v_lo, v_hi)
    second = np.where(low_first, v_hi, v_lo)
    return np.stack([first, second], axis=1).reshape(-1, buckets.shape[2])


def extreme_rows(table: np.ndarray, every: int) -> np.ndarray:
    """Indices of the rows to keep of (rows, columns) ``table``: row 0, the last row, and in each
    bucket of ``every`` steps after row 0 the rows where some column has its bucket minimum or
    maximum (at most 2·columns a bucket)."""
    table = np.asarray(table)
    n = len(table)
    if every <= 1 or n <= 2:
        return np.arange(n)
    body = table[1:]
    whole = len(body) // every
    keep = [np.array([0, n - 1])]
    if whole:
        b = body[: whole * every].reshape(whole, every, -1)
        start = 1 + every * np.arange(whole)[:, None]
        keep += [(start + b.argmin(axis=1)).ravel(), (start + b.argmax(axis=1)).ravel()]
    rest = body[whole * every :]
    if len(rest):
        start = 1 + whole * every
        keep += [start + rest.argmin(axis=0), start + rest.argmax(axis=0)]
    return np.unique(np.concatenate(keep))


def rows_after(n_rows: int, every: int) -> int:
    """How many rows ``envelope`` makes of ``n_rows``."""
    if every <= 1 or n_rows <= 2:
        return n_rows
    body = n_rows - 1
    whole, rest = divmod(body, every)
    return 1 + 2 * whole + (rest if rest < 2 else 2)


def every_for(n_rows: int, max_rows: int) -> int:
    """The smallest bucket that makes at most ``max_rows`` (≥ 3) rows of ``n_rows``."""
    if n_rows <= max_rows:
        return 1
    if max_rows < 3:
        raise ValueError(f"a min–max decimation keeps at least 3 rows, not {max_rows}")
    every = max(2, math.ceil((n_rows - 1) / ((max_rows - 1) // 2)))
    while rows_after(n_rows, every) > max_rows:
        every += 1
    return every
