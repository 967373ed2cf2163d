"""Virtual frames: the rigid motion that puts a module's cable at the bottom (§4.1).

Planning for a module happens in its *virtual frame*, where its cable edge is
SOUTH. The four frames are proper rotations of the workspace (determinant
+1) followed by the translation that maps the workspace onto
``[0, W'] x [0, H']``:

    SOUTH  (x, y) -> (x,      y    )    W' = W, H' = H
    NORTH  (x, y) -> (W - x,  H - y)    W' = W, H' = H
    EAST   (x, y) -> (y,      W - x)    W' = H, H' = W
    WEST   (x, y) -> (H - y,  x    )    W' = H, H' = W

Each maps axis-aligned rectangles onto axis-aligned rectangles, so shadows
stay boxes, and each sends its own edge to ``v = 0``. A frame is stored as
an integer matrix plus an offset so that one ``apply`` serves all four, and
the inverse is the transposed matrix (rotations are orthogonal).
"""

from __future__ import annotations

from dataclasses import dataclass

from tether.model.world import Edge, Point, Rect, Workspace

# (a, b, c, d): u = a*x + b*y + tu, v = c*x + d*y + tv
_MATRIX: dict[Edge, tuple[int, int, int, int]] = {
    Edge.SOUTH: (1, 0, 0, 1),
    Edge.NORTH: (-1, 0, 0, -1),
    Edge.EAST: (0, 1, -1, 0),
    Edge.WEST: (0, -1, 1, 0),
}


@dataclass(frozen=True, slots=True)
class Frame:
    """The virtual frame of a module whose cable runs to ``edge``."""

    edge: Edge
    a: int
    b: int
    c: int
    d: int
    tu: float
    tv: float
    width: float   # W' of the virtual workspace
    height: float  # H' of the virtual workspace

    @staticmethod
    def of(edge: Edge, workspace: Workspace) -> Frame:
        a, b, c, d = _MATRIX[edge]
        w, h = workspace.width, workspace.height
        # Offsets chosen so the workspace corners map onto [0, W'] x [0, H'].
        tu = -min(0.0, a * w) - min(0.0, b * h)
        tv = -min(0.0, c * w) - min(0.0, d * h)
        vw, vh = (w, h) if b == 0 else (h, w)
        return Frame(edge, a, b, c, d, float(tu), float(tv), float(vw), float(vh))

    def to_virtual(self, p: Point) -> Point:
        x, y = p
        return (self.a * x + self.b * y + self.tu, self.c * x + self.d * y + self.tv)

    def to_world(self, q: Point) -> Point:
        # Inverse of an orthogonal matrix is its transpose.
        u, v = q[0] - self.tu, q[1] - self.tv
        return (self.a * u + self.c * v, self.b * u + self.d * v)

    def world_axis(self, k: int) -> int:
        """Which world axis (0: x, 1: y) virtual axis k (0: u, 1: v) runs along."""
        return k if self.b == 0 else 1 - k

    def coordinate_to_world(self, k: int, value: float) -> float:
        """Virtual coordinate k -> the world coordinate along world_axis(k):
        one axis of to_world, for a value whose other coordinate is known in
        the world already (a via point sharing it with a path's start or goal)."""
        if self.b == 0:
            coef, shift = (self.a, self.tu) if k == 0 else (self.d, self.tv)
        else:
            coef, shift = (self.b, self.tu) if k == 0 else (self.c, self.tv)
        return coef * (value - shift)

    def vector_to_virtual(self, p: Point) -> Point:
        """A displacement (no translation), e.g. a tool offset or a size."""
        x, y = p
        return (self.a * x + self.b * y, self.c * x + self.d * y)

    def size_to_virtual(self, size: tuple[float, float]) -> tuple[float, float]:
        """A module's (w, h) as seen in this frame (swapped by quarter turns)."""
        return size if self.b == 0 else (size[1], size[0])

    def rect_to_virtual(self, r: Rect) -> Rect:
        u0, v0 = self.to_virtual((r.x0, r.y0))
        u1, v1 = self.to_virtual((r.x1, r.y1))
        return Rect(min(u0, u1), min(v0, v1), max(u0, u1), max(v0, v1))

    def rect_to_world(self, r: Rect) -> Rect:
        x0, y0 = self.to_world((r.x0, r.y0))
        x1, y1 = self.to_world((r.x1, r.y1))
        return Rect(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))

    def edge_to_virtual(self, edge: Edge) -> Edge:
        """Where another module's cable edge lies in this frame (§4.1's WEST/EAST/NORTH/SOUTH obstacles)."""
        return _EDGE_IN_FRAME[self.edge][edge]


def _edge_images() -> dict[Edge, dict[Edge, Edge]]:
    # The outward normal of each edge, rotated by the frame's matrix, names
    # the edge it becomes.
    normal = {Edge.SOUTH: (0, -1), Edge.NORTH: (0, 1), Edge.EAST: (1, 0), Edge.WEST: (-1, 0)}
    by_normal = {v: k for k, v in normal.items()}
    table: dict[Edge, dict[Edge, Edge]] = {}
    for frame_edge, (a, b, c, d) in _MATRIX.items():
        table[frame_edge] = {
            e: by_normal[(a * nx + b * ny, c * nx + d * ny)] for e, (nx, ny) in normal.items()
        }
    return table


_EDGE_IN_FRAME = _edge_images()
