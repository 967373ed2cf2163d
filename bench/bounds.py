"""A lower bound on a module's own travel that does not depend on the order
in which its requests are served (for the throughput benchmark).

Served on availability, a module's requests may run in any order, so the
least time it needs for them is the shortest Hamiltonian path from where it
starts through all their destinations, each leg at its straight-line
minimum time. That is a travelling-salesman problem; its Held–Karp bound is
a valid lower bound and usually within a few per cent:

- close the path into a tour with a node z joined to the start at cost -M
  (so every cheapest 1-tree uses that edge) and to every destination at 0;
- a 1-tree (a spanning tree of the other nodes plus z's two cheapest edges)
  costs at most as much as any tour, also after adding node penalties pi to
  every edge's ends and subtracting 2 * sum(pi); raise pi on nodes of degree
  above 2 and lower it below 2 (subgradient steps), keeping the best bound.

Pure: numbers in, a number out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

Point = tuple[float, float]


def travel_bound(leg_time: Callable[[float], float], start: Point, destinations: Sequence[Point],
                 rounds: int = 120) -> float:
    """A lower bound on the least time to visit every destination from start."""
    pts = [start, *destinations]
    n = len(pts)
    if n == 1:
        return 0.0
    if n == 2:
        return leg_time(math.dist(*pts))
    big = 1e6
    cost = np.zeros((n + 1, n + 1))            # nodes 0..n-1 the points, n the closing node z
    for i in range(n):
        for j in range(i + 1, n):
            cost[i, j] = cost[j, i] = leg_time(math.dist(pts[i], pts[j]))
    cost[n, 0] = cost[0, n] = -big
    pi = np.zeros(n + 1)
    best = -math.inf
    step = float(np.mean(cost[:n, :n])) / 10 or 1.0
    for _ in range(rounds):
        c = cost + pi[:, None] + pi[None, :]
        weight, degree = _one_tree(c, n)
        best = max(best, weight - 2 * pi.sum() + big)
        g = degree - 2
        if not g.any():             # the 1-tree is a tour: the bound is exact
            break
        pi += step * g
        step *= 0.95
    return max(best, 0.0)


def _one_tree(c: np.ndarray, z: int) -> tuple[float, np.ndarray]:
    """Minimum spanning tree of the nodes but z (Prim), plus z's two cheapest edges."""
    m = z                                     # the tree's nodes are 0..z-1 (z: the closing node)
    degree = np.zeros(z + 1)
    in_tree = np.zeros(m, dtype=bool)
    in_tree[0] = True
    near = c[0, :m].copy()
    parent = np.zeros(m, dtype=int)
    weight = 0.0
    for _ in range(m - 1):
        near_masked = np.where(in_tree, np.inf, near)
        k = int(np.argmin(near_masked))
        weight += near_masked[k]
        degree[k] += 1
        degree[parent[k]] += 1
        in_tree[k] = True
        closer = c[k, :m] < near
        near = np.where(closer, c[k, :m], near)
        parent = np.where(closer, k, parent)
    two = np.argsort(c[z, :m])[:2]
    weight += c[z, two].sum()
    degree[two] += 1
    degree[z] = 2
    return float(weight), degree
