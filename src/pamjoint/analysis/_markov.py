"""The mean first passage's chain: the images of a noisy map from a grid of cells, most
of them interpolated where that cannot move one into another cell (:func:`cell_images`),
and the mean number of steps before the chain is absorbed, accurate however rare
absorption is (:func:`absorption_time`)."""

from __future__ import annotations

import math

import numpy as np

_DENSE_CELLS = 1000  # a chain larger than this is tried by sparse LU first
_SPARSE_TRUSTED = 1e8  # steps: below, LU's relative error (~ m * 1e-16 * growth) is < 1e-6
EXACT_EVERY = 4  # cells: a map's images are computed exactly at every 4th cell, and ...
_AGREED = 1e-8  # ... between them interpolated where two cubics agree this closely
_TRUST = 100.0  # and the image lies farther than this many times their difference
_EDGE_GUARD = 1e-6  # plus this from every cell edge (the map's units)
_STENCIL = np.array([-1.0, 0.0, 1.0, 2.0])  # the cubic's nodes, in steps of EXACT_EVERY cells


def cell_images(compute, maps: int, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inside, image): the images of ``maps`` smooth maps of an interval (a noisy map at
    each quadrature node) from the centres of the equal cells between ``edges``, and
    whether each is a success inside the interval, ``[k, i]`` for map k from cell i.
    ``compute(pairs)`` computes them exactly: ``[(inside, image)]`` for ``[(k, i)]``.

    Only every EXACT_EVERY-th cell's images are computed at first. Another cell's image
    is the cubic through four of them, kept where a second cubic (its stencil shifted by
    one) agrees with it to _AGREED and it lies inside the interval, farther than _TRUST
    times their difference plus _EDGE_GUARD from every cell edge: it then falls into the
    cell the exact image falls into (the guard is 1000 times the largest interpolation
    error seen on the joints' maps). Every other image is computed exactly: near a cell
    edge, next to a failure, at a kink of the map, at the ends. The chain is the one of
    exact images at about a third of their cost (``tests/test_disturbances.py`` compares
    the two)."""
    n = len(edges) - 1
    width = (edges[-1] - edges[0]) / n
    every = EXACT_EVERY
    inside = np.zeros((maps, n), dtype=bool)
    image = np.zeros((maps, n))

    def fill(pairs):
        for (k, i), (ok, y) in zip(pairs, compute(pairs), strict=True):
            inside[k, i], image[k, i] = ok, y

    fill([(k, i) for k in range(maps) for i in range(0, n, every)])
    rest = np.array([i for i in range(n) if i % every], dtype=int)
    base = rest // every * every
    shift = np.where(base + 3 * every < n, 1.0, -1.0)  # the second stencil's side
    nodes_a = np.broadcast_to(_STENCIL, (rest.size, 4))
    nodes_b = nodes_a + shift[:, None]
    t = (rest - base) / every
    cols_a = base[:, None] + every * nodes_a.astype(int)
    cols_b = base[:, None] + every * nodes_b.astype(int)
    whole = (np.minimum(cols_a.min(1), cols_b.min(1)) >= 0) & (
        np.maximum(cols_a.max(1), cols_b.max(1)) < n
    )
    cols_a, cols_b = np.clip(cols_a, 0, n - 1), np.clip(cols_b, 0, n - 1)
    w_a, w_b = _lagrange(t, nodes_a), _lagrange(t, nodes_b)
    exact = []
    for k in range(maps):
        good = whole & inside[k, cols_a].all(1) & inside[k, cols_b].all(1)
        y_a = (w_a * image[k, cols_a]).sum(1)
        differ = np.abs(y_a - (w_b * image[k, cols_b]).sum(1))
        at = (y_a - edges[0]) / width
        gap = np.minimum(at - np.floor(at), np.ceil(at) - at) * width  # to the nearest edge
        within = (y_a > edges[0]) & (y_a < edges[-1])  # a dip out between the nodes
        keep = good & within & (differ <= _AGREED) & (gap > _TRUST * differ + _EDGE_GUARD)
        inside[k, rest[keep]], image[k, rest[keep]] = True, y_a[keep]
        exact += [(k, int(i)) for i in rest[~keep]]
    if exact:
        fill(exact)
    return inside, image


def distinct(values: list) -> tuple[list, np.ndarray]:
    """(the distinct values in their first order, each value's index among them): the
    quadrature nodes of a noise clipped at zero map alike, and are mapped once."""
    out = list(dict.fromkeys(values))
    return out, np.array([out.index(v) for v in values], dtype=int)


def _lagrange(t: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The weights of the cubic through ``nodes`` (rows of four) at ``t``."""
    w = np.ones_like(nodes)
    for j in range(4):
        for m in range(4):
            if m != j:
                w[:, j] *= (t - nodes[:, m]) / (nodes[:, j] - nodes[:, m])
    return w


def absorption_time(q, absorbed, start: int) -> float:
    """Mean number of steps before absorption from state ``start`` of a chain with
    transition matrix ``q`` among its states (dense or scipy sparse) and chance
    ``absorbed[i]`` of absorption from state i, by state reduction (Grassmann, Taksar
    and Heyman): the states other than ``start`` are censored out one by one, each
    one's exit chance taken as the sum of its outflows (never as 1 - q_ii), so no step
    subtracts and the answer keeps its relative accuracy however rare absorption is
    (``solve(I - Q, 1)`` loses it once absorption per step nears the round-off of 1).
    ``inf`` when absorption is never reached from ``start``.

    A large sparse chain (a walker's mesh: thousands of cells) is solved by sparse LU
    first: its relative error is about the answer times the round-off (cond(I - Q) grows
    with the passage time), so an answer under ``_SPARSE_TRUSTED`` steps is kept and a
    longer one is reduced densely."""
    n = q.shape[0]
    if hasattr(q, "tocsc") and n > _DENSE_CELLS:
        from scipy.sparse import identity
        from scipy.sparse.linalg import spsolve

        m = float(spsolve((identity(n) - q).tocsc(), np.ones(n))[start])
        if math.isfinite(m) and 0.0 < m < _SPARSE_TRUSTED:
            return m
    q = q.toarray() if hasattr(q, "toarray") else np.array(q, dtype=float)
    order = [start] + [i for i in range(n) if i != start]  # ``start`` is censored last
    q = q[np.ix_(order, order)]
    a = np.asarray(absorbed, dtype=float)[order].copy()
    r = np.ones(n)  # steps spent, accumulated onto the states left
    for k in range(n - 1, 0, -1):
        into = q[:k, k]
        out = a[k] + q[k, :k].sum()  # 1 - q_kk, as a sum of outflows
        rows = np.flatnonzero(into > 0.0)
        if out == 0.0:  # a trap that never fails: whoever enters it never fails either
            r[rows] = math.inf
            continue
        if not rows.size:
            continue
        w = into[rows] / out
        cols = np.flatnonzero(q[k, :k])  # only these change: the chain's rows are sparse
        q[np.ix_(rows, cols)] += np.outer(w, q[k, cols])
        a[rows] += w * a[k]
        r[rows] += w * r[k]
    if a[0] == 0.0 or not math.isfinite(r[0]):
        return math.inf
    m = r[0] / a[0]
    return float(m) if math.isfinite(m) else math.inf


def passage_text(m: float, unit: str = "cycles") -> str:
    """A mean first passage time as a reader should take it: an order of magnitude (the
    chain's cells and quadrature decide the second digit), or in words when the chain
    has no failure to resolve."""
    if not math.isfinite(m):
        return (
            f"no failure the chain resolves (the widest noise of its quadrature never ends "
            f"the {'walk' if unit == 'steps' else 'swing'})"
        )
    if m < 1000.0:
        return f"about {m:.2g} {unit}"
    mantissa, exponent = f"{m:.0e}".split("e")
    return f"about {mantissa}e{int(exponent)} {unit} (an order of magnitude)"
