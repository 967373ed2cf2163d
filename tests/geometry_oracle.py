"""Shapely oracle for the contour kernel: regions built straight from DESIGN.md §1-2.

Nothing here uses the contour code: a standing obstacle is its shadow box, a
moving one the union over its path's segments of the convex hull of its
shadows at the segment's ends, and the planning module's motion along a
straight segment the convex hull of its shadows at both ends.
"""

from __future__ import annotations

import shapely

from tether.model.geometry import Obstacle, Stand
from tether.model.world import Module, Point, Workspace


def shadow_poly(m: Module, ws: Workspace, at: Point) -> shapely.Polygon:
    r = m.shadow(ws, at)
    return shapely.box(r.x0, r.y0, r.x1, r.y1)


def obstacle_region(ob: Obstacle, ws: Workspace) -> shapely.Geometry:
    if isinstance(ob.placement, Stand):
        return shadow_poly(ob.module, ws, ob.placement.at)
    path = ob.placement.path
    if len(path) == 1:
        return shadow_poly(ob.module, ws, path[0])
    hulls = [shapely.union(shadow_poly(ob.module, ws, p), shadow_poly(ob.module, ws, q)).convex_hull
             for p, q in zip(path, path[1:])]
    return shapely.union_all(hulls)


def swept_region(m: Module, ws: Workspace, p: Point, q: Point) -> shapely.Geometry:
    return shapely.union(shadow_poly(m, ws, p), shadow_poly(m, ws, q)).convex_hull


def overlap_area(region: shapely.Geometry, regions: list[shapely.Geometry]) -> float:
    return max((region.intersection(r).area for r in regions), default=0.0)
