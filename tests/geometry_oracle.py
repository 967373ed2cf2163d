"""Shapely oracle for the contour kernel: regions built straight from docs/design.md §1-2.

Nothing here uses the contour code: a standing obstacle is its shadow box, a
moving one the union over its path's segments of the region its shadow
sweeps (the convex hull of its unclipped shadows at the segment's ends,
clipped to the workspace), and the planning module's motion along a
straight segment the same region.
"""

from __future__ import annotations

import shapely

from tether.model.cspace import Obstacle, Stand
from tether.model.world import Module, Point, Workspace


def shadow_poly(m: Module, ws: Workspace, at: Point) -> shapely.Polygon:
    r = m.shadow(ws, at)
    return shapely.box(r.x0, r.y0, r.x1, r.y1)


def unclipped_poly(m: Module, ws: Workspace, at: Point) -> shapely.Polygon:
    """The shadow before clipping: the grown footprint, its cable side pushed
    to the edge (further, if the clearance pokes past it). It moves linearly
    with the module, so a straight motion sweeps the hull of its two ends;
    clipping that hull to the (convex) workspace gives the union of the
    clipped shadows on the way. The hull of the two *clipped* end shadows is
    not that union: where clipping cut a corner at one end, the shadows in
    between still reach past the cut line."""
    r = m.footprint(at, ws.clearance)
    x0, y0, x1, y1 = r.x0, r.y0, r.x1, r.y1
    if m.cable.value == "south":
        y0 = min(y0, 0.0)
    elif m.cable.value == "north":
        y1 = max(y1, ws.height)
    elif m.cable.value == "west":
        x0 = min(x0, 0.0)
    else:
        x1 = max(x1, ws.width)
    return shapely.box(x0, y0, x1, y1)


def swept_region(m: Module, ws: Workspace, p: Point, q: Point) -> shapely.Geometry:
    hull = shapely.union(unclipped_poly(m, ws, p), unclipped_poly(m, ws, q)).convex_hull
    return hull.intersection(shapely.box(0.0, 0.0, ws.width, ws.height))


def obstacle_region(ob: Obstacle, ws: Workspace) -> shapely.Geometry:
    if isinstance(ob.placement, Stand):
        return shadow_poly(ob.module, ws, ob.placement.at)
    path = ob.placement.path
    if len(path) == 1:
        return shadow_poly(ob.module, ws, path[0])
    return shapely.union_all([swept_region(ob.module, ws, p, q) for p, q in zip(path, path[1:])])


def overlap_area(region: shapely.Geometry, regions: list[shapely.Geometry]) -> float:
    return max((region.intersection(r).area for r in regions), default=0.0)
