"""The ribbed PneuNet finger: its parameters, its solid/cavity layout and its surface mesh.

Coordinates
-----------
Two frames are used, both in metres.

*Material coordinates* ``(s, y, h)``: ``s`` runs along the finger from the root (``s = 0``,
the face bonded to the mounting plate) to the tip (``s = length_m`` at mid-height); ``y`` runs
across the width, ``-width_m/2 .. width_m/2``; ``h`` is the height above the outer face of the
strain-limiting base, ``0 .. height_m``. The ribs stand on the base at ``h > base_thickness_m``.

*Finger frame* ``(x, y, z)``, attached to the mounting plate at the root of the inner face: ``x``
points from the finger towards the gripper axis (the side the finger bends to), ``z`` points up,
away from the finger, and ``y = z x x``. A material point ``(s, y, h)`` sits at
``x = -h, y = y, z = -s`` before deformation, so the finger hangs along ``-z`` and its
strain-limiting face is the plane ``x = 0``. FEM sweeps, MuJoCo sites and the sweep CSV
(``tip_dx_mm``, ``tip_dy_mm``, ``tip_dz_mm``) all use this frame.

Layout (defaults: the finger of Jo & Ngu 2024, 62 x 20 x 25 mm)
-----------------------------------------------------------------
* a solid strain-limiting base ``0 <= h <= base_thickness_m`` over the whole length;
* a solid proximal cap ``0 <= s <= proximal_cap_m``;
* ``n_ribs`` bellow ribs, each a hollow box of outer length ``rib_length_m`` (walls of
  ``wall_thickness_m`` on all sides but the base), separated by open gaps of ``rib_gap_m``;
* a tunnel of ``tunnel_width_m`` x ``tunnel_height_m`` on top of the base that joins the
  chambers through the gaps, inside a bridge with walls and roof of ``wall_thickness_m``;
* a solid distal cap from the last rib to the tip, whose end face is an arc of
  ``tip_arc_radius_m`` in the ``s``-``h`` plane, centred at mid-height, so that the tip
  material point ``(length_m, 0, height_m/2)`` is the finger's farthest point.

The paper gives the envelope, the 1 mm walls, the 5 mm base and the 30 mm arc but not the
rib count or the chamber sizes. The defaults (8 ribs of 1 + 3 + 1 mm at a 7 mm pitch, 2 mm
gaps, a 4 x 2 mm tunnel, 2 mm proximal cap, 6 mm distal cap) fill the envelope; they are
documented in ``calibration/README.md`` with the FEM identification that uses them.

The layout is a union of axis-aligned boxes in material coordinates, so it is described
exactly by a tensor grid whose lines lie on every wall, chamber and tunnel boundary
(:meth:`FingerGeometry.grid_lines`) and a cell classification (:meth:`classify`). The FEM
mesh and the surface mesh are both built from that grid; the tip arc is produced by
stretching the distal cap along ``s`` (:meth:`FingerGeometry.morph_s`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from softgrip_env import ranges
from softgrip_env.checks import check_int, check_real, fmt, range_text
from softgrip_env.io_utils import atomic_write_bytes

OUTSIDE = 0
"""Cell label: outside the finger (including the open gaps between ribs)."""
SOLID = 1
"""Cell label: silicone."""
CAVITY = 2
"""Cell label: the closed pressurised chamber (rib chambers and connecting tunnel)."""


_FEATURE_FIELDS = (
    "wall_thickness_m",
    "base_thickness_m",
    "rib_chamber_length_m",
    "rib_gap_m",
    "proximal_cap_m",
    "tunnel_width_m",
    "tunnel_height_m",
)
"""The sizes of a finger's parts (m), each in :data:`softgrip_env.ranges.FINGER_FEATURE_M`."""


@dataclass(frozen=True, kw_only=True)
class FingerGeometry:
    """Geometry of one ribbed pneumatic finger. All lengths in metres.

    Attributes:
        length_m: root to tip at mid-height (m).
        width_m: across the finger (m).
        height_m: strain-limiting face to rib tops (m).
        tip_arc_radius_m: radius of the arched end face in the length-height plane (m).
        wall_thickness_m: chamber walls, roofs and tunnel walls (m).
        base_thickness_m: the solid strain-limiting base (m).
        n_ribs: number of bellow ribs (dimensionless count).
        rib_chamber_length_m: inner length of each rib chamber along the finger (m).
        rib_gap_m: open gap between neighbouring ribs (m).
        proximal_cap_m: solid block at the root (m).
        tunnel_width_m: width of the tunnel joining the chambers (m).
        tunnel_height_m: height of that tunnel above the base (m).
    """

    length_m: float = 0.062
    width_m: float = 0.020
    height_m: float = 0.025
    tip_arc_radius_m: float = 0.030
    wall_thickness_m: float = 0.001
    base_thickness_m: float = 0.005
    n_ribs: int = 8
    rib_chamber_length_m: float = 0.003
    rib_gap_m: float = 0.002
    proximal_cap_m: float = 0.002
    tunnel_width_m: float = 0.004
    tunnel_height_m: float = 0.002

    def __post_init__(self) -> None:
        # Each field against its physical range (softgrip_env.ranges), stored as a plain float/int,
        # then against the fields it depends on, in an order that keeps every range non-empty.
        def put(name: str, value: float | int) -> None:
            object.__setattr__(self, name, value)

        put("length_m", ranges.FINGER_LENGTH_M.check("length_m", self.length_m))
        for name in ("width_m", "height_m"):
            put(name, ranges.FINGER_SECTION_M.check(name, getattr(self, name)))
        put("tip_arc_radius_m", ranges.TIP_ARC_RADIUS_M.check("tip_arc_radius_m", self.tip_arc_radius_m))
        for name in _FEATURE_FIELDS:
            put(name, ranges.FINGER_FEATURE_M.check(name, getattr(self, name)))
        put("n_ribs", check_int("n_ribs", self.n_ribs, *ranges.N_RIBS))
        w, h, t = self.width_m, self.height_m, self.wall_thickness_m
        # across the width: two side walls, the two tunnel walls and a tunnel; over the height:
        # the base, the tunnel, its roof and the chamber roof
        ranges.FINGER_FEATURE_M.check(
            "wall_thickness_m",
            t,
            hi=min(w / 4, h / 2),
            reason=f"four walls must leave room for the tunnel across width_m={w!r} and two for the base "
            f"and the tunnel over height_m={h!r}",
        )
        ranges.FINGER_FEATURE_M.check(
            "base_thickness_m",
            self.base_thickness_m,
            hi=h - 2 * t,
            reason=f"it must leave room for the tunnel and two walls of wall_thickness_m={t!r} under height_m={h!r}",
        )
        ranges.FINGER_FEATURE_M.check(
            "tunnel_width_m",
            self.tunnel_width_m,
            hi=self.chamber_width_m - 2 * t,
            hi_open=False,
            reason=f"the tunnel and its walls must fit in the chamber: width_m={w!r} less four walls of "
            f"wall_thickness_m={t!r}",
        )
        ranges.FINGER_FEATURE_M.check(
            "tunnel_height_m",
            self.tunnel_height_m,
            hi=self.chamber_height_m - t,
            hi_open=False,
            reason=f"the tunnel and its roof must fit under the chamber roof: height_m={h!r} less "
            f"base_thickness_m={self.base_thickness_m!r} and two walls of wall_thickness_m={t!r}",
        )
        r = self.tip_arc_radius_m
        if not r >= h / 2:
            raise ValueError(
                f"tip_arc_radius_m={r!r} is smaller than half of height_m={h!r}: valid range of tip_arc_radius_m "
                f"is {range_text(h / 2, ranges.TIP_ARC_RADIUS_M.hi, unit='m')} for this height, or lower "
                f"height_m to at most {fmt(2 * r)} m for this radius"
            )
        if not self.distal_cap_start_m < self.tip_end_s_m(0.0):
            # room left for the ribs along the strain-limiting face (h = 0), where the arc cuts deepest
            sag = self.length_m - self.tip_end_s_m(0.0)
            need = self.distal_cap_start_m + sag
            room = self.tip_end_s_m(0.0) - self.proximal_cap_m
            longest = (room - (self.n_ribs - 1) * self.rib_gap_m) / self.n_ribs - 2 * t
            most_ribs = math.ceil((room + self.rib_gap_m) / self.rib_pitch_m) - 1
            options = []
            if need < ranges.FINGER_LENGTH_M.hi:
                options.append(f"length_m {range_text(need, ranges.FINGER_LENGTH_M.hi, lo_open=True, unit='m')}")
            if longest > 0:
                options.append(f"rib_chamber_length_m {range_text(0.0, longest, lo_open=True, hi_open=True, unit='m')}")
            if most_ribs >= 1:
                options.append(f"n_ribs integers 1..{most_ribs}")
            if not options:
                options.append("none; make proximal_cap_m, rib_gap_m or wall_thickness_m smaller")
            raise ValueError(
                f"the ribs do not fit in length_m={self.length_m!r}: n_ribs={self.n_ribs} ribs of "
                f"rib_chamber_length_m={self.rib_chamber_length_m!r} with wall_thickness_m={t!r}, "
                f"rib_gap_m={self.rib_gap_m!r}, proximal_cap_m={self.proximal_cap_m!r} and the tip arc "
                f"(tip_arc_radius_m={r!r} over height_m={h!r}) need "
                f"length_m > {fmt(need)} m; valid ranges with the other fields kept: " + ", or ".join(options)
            )

    # ------------------------------------------------------------------ derived sizes
    @property
    def rib_length_m(self) -> float:
        """Outer length of one rib along the finger (m)."""
        return self.rib_chamber_length_m + 2 * self.wall_thickness_m

    @property
    def rib_pitch_m(self) -> float:
        """Distance between the starts of neighbouring ribs (m)."""
        return self.rib_length_m + self.rib_gap_m

    @property
    def chamber_width_m(self) -> float:
        """Inner width of a rib chamber (m)."""
        return self.width_m - 2 * self.wall_thickness_m

    @property
    def chamber_height_m(self) -> float:
        """Inner height of a rib chamber, from the base to the roof (m)."""
        return self.height_m - self.base_thickness_m - self.wall_thickness_m

    @property
    def distal_cap_start_m(self) -> float:
        """Arc length at which the solid distal cap begins (m)."""
        return self.proximal_cap_m + self.n_ribs * self.rib_length_m + (self.n_ribs - 1) * self.rib_gap_m

    @property
    def rib_starts_m(self) -> np.ndarray:
        """Arc length of the proximal face of each rib, shape (n_ribs,) (m)."""
        return self.proximal_cap_m + self.rib_pitch_m * np.arange(self.n_ribs)

    @property
    def tip_point_m(self) -> np.ndarray:
        """The tip material point in the finger frame, (x, y, z) (m).

        It is the centre of the end face: mid-width, mid-height, at ``s = length_m``. The FEM
        reports its displacement and the MuJoCo sites ``finger<i>_tip`` sit on it.
        """
        return np.array([-self.height_m / 2, 0.0, -self.length_m])

    def tip_end_s_m(self, h_m: float | np.ndarray) -> float | np.ndarray:
        """Arc length of the arched end face at height ``h_m`` (m)."""
        r = self.tip_arc_radius_m
        dh = np.asarray(h_m, dtype=float) - self.height_m / 2
        out = self.length_m - r + np.sqrt(np.maximum(r * r - dh * dh, 0.0))
        return float(out) if np.ndim(out) == 0 else out

    # ------------------------------------------------------------------ layout as a grid
    def grid_lines(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The coarsest tensor grid that resolves the layout, in material coordinates.

        Returns:
            (s_lines, y_lines, h_lines): sorted, unique grid coordinates (m). The last ``s``
            line is ``length_m``; cells beyond ``distal_cap_start_m`` are stretched onto the arc
            by :meth:`morph_s`.
        """
        t = self.wall_thickness_m
        s = [0.0, self.proximal_cap_m]
        for s0 in self.rib_starts_m:
            s += [s0, s0 + t, s0 + t + self.rib_chamber_length_m, s0 + self.rib_length_m]
        s += [self.distal_cap_start_m, self.length_m]
        w2, tw2 = self.width_m / 2, self.tunnel_width_m / 2
        # y = 0 and h = height/2 are grid lines so that the tip material point is a grid node
        # and the mid-width plane can serve as a symmetry plane.
        y = [-w2, -w2 + t, -tw2 - t, -tw2, 0.0, tw2, tw2 + t, w2 - t, w2]
        hb = self.base_thickness_m
        h = [0.0, hb, hb + self.tunnel_height_m, hb + self.tunnel_height_m + t, self.height_m / 2]
        h += [self.height_m - t, self.height_m]
        return tuple(np.unique(np.round(np.asarray(v), 12)) for v in (s, y, h))

    def classify(self, s_m: np.ndarray, y_m: np.ndarray, h_m: np.ndarray) -> np.ndarray:
        """Label points in the *unmorphed* box ``[0, length_m] x [-w/2, w/2] x [0, height_m]``.

        Points are meant to be cell centres of a grid refined from :meth:`grid_lines`, where
        the label is constant over each cell.

        Args:
            s_m: arc length coordinates (m), any shape.
            y_m: width coordinates (m), same shape.
            h_m: height coordinates (m), same shape.

        Returns:
            Integer array of :data:`OUTSIDE`, :data:`SOLID` or :data:`CAVITY`.
        """
        s, y, h = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (s_m, y_m, h_m)))
        t = self.wall_thickness_m
        hb = self.base_thickness_m
        label = np.full(s.shape, OUTSIDE, dtype=np.int8)
        inside_box = (s >= 0) & (s <= self.length_m) & (np.abs(y) <= self.width_m / 2)
        inside_box &= (h >= 0) & (h <= self.height_m)
        # Rib index and position within its pitch.
        rel = s - self.proximal_cap_m
        k = np.floor(rel / self.rib_pitch_m)
        local = rel - k * self.rib_pitch_m
        in_rib_range = (k >= 0) & (k < self.n_ribs)
        in_rib = in_rib_range & (local < self.rib_length_m)
        in_gap = in_rib_range & ~in_rib & (k < self.n_ribs - 1)
        in_chamber = (
            in_rib
            & (local > t)
            & (local < t + self.rib_chamber_length_m)
            & (np.abs(y) < self.chamber_width_m / 2)
            & (h > hb)
            & (h < self.height_m - t)
        )
        in_tunnel = (np.abs(y) < self.tunnel_width_m / 2) & (h > hb) & (h < hb + self.tunnel_height_m)
        # the tunnel runs from the first chamber to the last, through the inner rib walls and the gaps
        in_tunnel &= (s > self.proximal_cap_m + t) & (s < self.distal_cap_start_m - t)
        in_bridge = (np.abs(y) < self.tunnel_width_m / 2 + t) & (h < hb + self.tunnel_height_m + t)
        solid = inside_box.copy()
        # open gaps between ribs, except the base and the tunnel bridge
        solid &= ~(in_gap & (h > hb) & ~in_bridge)
        cavity = inside_box & (in_chamber | in_tunnel)
        label[solid] = SOLID
        label[cavity] = CAVITY
        return label

    def morph_s(self, s_m: np.ndarray, h_m: np.ndarray) -> np.ndarray:
        """Map grid arc lengths onto the arched end: identity up to the distal cap, then a
        linear stretch so that ``s = length_m`` lands on the arc at every height (m)."""
        s = np.asarray(s_m, dtype=float)
        s0 = self.distal_cap_start_m
        frac = (s - s0) / (self.length_m - s0)
        end = self.tip_end_s_m(h_m)
        return np.where(s > s0, s0 + frac * (end - s0), s)

    @staticmethod
    def material_to_finger_frame(s_m: np.ndarray, y_m: np.ndarray, h_m: np.ndarray) -> np.ndarray:
        """Finger-frame coordinates ``(x, y, z) = (-h, y, -s)`` of material points (m), shape (..., 3)."""
        s, y, h = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (s_m, y_m, h_m)))
        return np.stack([-h, y, -s], axis=-1)

    # ------------------------------------------------------------------ volumes
    def cell_grid(
        self,
        max_cell_m: float | tuple[float, float, float] | None = None,
        s_range_m: tuple[float, float] | None = None,
    ) -> FingerGrid:
        """The layout on a tensor grid refined so that no cell exceeds ``max_cell_m``.

        Args:
            max_cell_m: largest cell size per axis (m), one value or ``(s, y, h)``; None keeps
                the coarsest grid.
            s_range_m: keep only the part of the finger between these arc lengths (m); the
                bounds become grid lines. Used to cut the finger into link slices.

        Returns:
            A :class:`FingerGrid`.
        """
        lines = list(self.grid_lines())
        if s_range_m is not None:
            lo, hi = s_range_m
            if not 0.0 <= lo < hi <= self.length_m:
                raise ValueError(f"s_range_m={s_range_m!r} is invalid: valid range is 0 <= lo < hi <= {self.length_m}")
            s = np.unique(np.concatenate([lines[0], [lo, hi]]))
            lines[0] = s[(s >= lo - 1e-12) & (s <= hi + 1e-12)]
        if max_cell_m is not None:
            sizes = (max_cell_m,) * 3 if np.ndim(max_cell_m) == 0 else tuple(max_cell_m)
            for i, size in enumerate(sizes):
                check_real("max_cell_m", size, 0.0, lo_open=True, unit="m")
                lines[i] = refine_lines(lines[i], size)
        s, y, h = lines
        sc, yc, hc = np.meshgrid(0.5 * (s[1:] + s[:-1]), 0.5 * (y[1:] + y[:-1]), 0.5 * (h[1:] + h[:-1]), indexing="ij")
        return FingerGrid(geometry=self, s_lines_m=s, y_lines_m=y, h_lines_m=h, labels=self.classify(sc, yc, hc))

    def solid_volume_m3(self) -> float:
        """Volume of silicone (m^3), exact for the box layout with the arched end."""
        return self.cell_grid(max_cell_m=(self.length_m, self.width_m, 2.5e-4)).volume_m3(SOLID)

    def cavity_volume_m3(self) -> float:
        """Volume of the closed chamber (m^3)."""
        return self.cell_grid().volume_m3(CAVITY)


def refine_lines(lines: np.ndarray, max_cell_m: float) -> np.ndarray:
    """Split every interval of ``lines`` into equal parts no longer than ``max_cell_m`` (m)."""
    out = [lines[:1]]
    for a, b in zip(lines[:-1], lines[1:], strict=True):
        n = max(1, int(math.ceil((b - a) / max_cell_m - 1e-9)))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


@dataclass(frozen=True, kw_only=True, eq=False)
class FingerGrid:
    """A finger layout on a tensor grid: grid lines (unmorphed material coordinates) and cell labels.

    Attributes:
        geometry: the finger.
        s_lines_m, y_lines_m, h_lines_m: grid coordinates (m).
        labels: cell labels, shape (ns-1, ny-1, nh-1).
    """

    geometry: FingerGeometry
    s_lines_m: np.ndarray
    y_lines_m: np.ndarray
    h_lines_m: np.ndarray
    labels: np.ndarray

    def node_positions_m(self) -> np.ndarray:
        """Finger-frame positions of all grid nodes with the tip arc applied, shape (ns, ny, nh, 3) (m)."""
        s, y, h = np.meshgrid(self.s_lines_m, self.y_lines_m, self.h_lines_m, indexing="ij")
        return FingerGeometry.material_to_finger_frame(self.geometry.morph_s(s, h), y, h)

    def volume_m3(self, label: int) -> float:
        """Volume of the cells with ``label`` after the tip morph (m^3).

        The morph is linear in ``s`` within a cell and varies with ``h``, so a cell's volume is
        its width times the integral over ``h`` of its morphed length; a cell height small
        compared with the arc radius makes the trapezoidal value used here exact to O(dh^2).
        """
        s, y, h = self.s_lines_m, self.y_lines_m, self.h_lines_m
        h_lo, h_hi = h[:-1], h[1:]
        sm_lo = self.geometry.morph_s(s[:, None], h_lo[None, :])
        sm_hi = self.geometry.morph_s(s[:, None], h_hi[None, :])
        ds = 0.5 * (np.diff(sm_lo, axis=0) + np.diff(sm_hi, axis=0))  # (ns-1, nh-1)
        vol = ds[:, None, :] * np.diff(y)[None, :, None] * (h_hi - h_lo)[None, None, :]
        return float(vol[self.labels == label].sum())

    def boundary_quads(self, inside: int, other: int | tuple[int, ...]) -> np.ndarray:
        """Faces between ``inside`` cells and ``other`` cells, as node index quads.

        Node indices are flat indices into :meth:`node_positions_m` (C order). Each quad is
        ordered counter-clockwise seen from the ``other`` side, so that its normal points out
        of the ``inside`` region.

        Args:
            inside: label of the region whose boundary is wanted.
            other: label(s) on the far side; :data:`OUTSIDE` includes the grid's outer faces.

        Returns:
            Integer array of shape (n, 4).
        """
        others = (other,) if isinstance(other, int) else tuple(other)
        lab = np.pad(self.labels, 1, constant_values=OUTSIDE)
        ns, ny, nh = len(self.s_lines_m), len(self.y_lines_m), len(self.h_lines_m)
        node = np.arange(ns * ny * nh).reshape(ns, ny, nh)
        quads = []
        for axis in range(3):
            for side in (-1, 1):
                nb = np.roll(lab, -side, axis=axis)[1:-1, 1:-1, 1:-1]
                me = lab[1:-1, 1:-1, 1:-1]
                mask = (me == inside) & np.isin(nb, others)
                i, j, k = np.nonzero(mask)
                quads.append(_cell_face_nodes(node, i, j, k, axis, side))
        # The map (s, y, h) -> (x, y, z) = (-h, y, -s) has determinant -1, so quads that are
        # counter-clockwise in material index space are clockwise in the finger frame.
        return np.concatenate(quads, axis=0)[:, ::-1]


def _cell_face_nodes(node: np.ndarray, i, j, k, axis: int, side: int) -> np.ndarray:
    """Node quads of the face of cells (i, j, k) normal to ``axis`` on ``side``, outward CCW.

    Orientation is worked out in material index space (s, y, h) taken as right-handed.
    """
    off = 1 if side > 0 else 0
    if axis == 0:
        a = i + off
        q = [node[a, j, k], node[a, j + 1, k], node[a, j + 1, k + 1], node[a, j, k + 1]]
    elif axis == 1:
        b = j + off
        q = [node[i, b, k], node[i, b, k + 1], node[i + 1, b, k + 1], node[i + 1, b, k]]
    else:
        c = k + off
        q = [node[i, j, c], node[i + 1, j, c], node[i + 1, j + 1, c], node[i, j + 1, c]]
    q = np.stack(q, axis=1)
    return q if side > 0 else q[:, ::-1]


# ---------------------------------------------------------------------- surface meshes
DEFAULT_MESH_CELL_M = (3.0e-3, 5.0e-3, 1.5e-3)
"""Surface-mesh cell size per axis (s, y, h) (m): fine enough in h to draw the tip arc smoothly
(the grid lines of :meth:`FingerGeometry.grid_lines` are always kept)."""


def _quads_to_mesh(grid: FingerGrid, quads: np.ndarray):
    import trimesh  # trimesh only to export the mesh: geometry stays light to import

    vertices = grid.node_positions_m().reshape(-1, 3)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=0)
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    # grid nodes are shared by construction, so no vertex merging is needed
    mesh.remove_unreferenced_vertices()
    return mesh


def ribbed_mesh(
    geometry: FingerGeometry,
    *,
    max_cell_m: float | tuple[float, float, float] = DEFAULT_MESH_CELL_M,
    s_range_m: tuple[float, float] | None = None,
):
    """The finger as a closed triangle mesh in the finger frame (m): outer skin and chamber walls.

    The mesh bounds the silicone: its outer surface has outward normals and the chamber's
    surface has normals pointing into the chamber (out of the silicone), so the mesh is a
    watertight solid whose enclosed volume is the silicone volume.

    Args:
        geometry: the finger.
        max_cell_m: largest grid cell per axis (m); smaller draws the tip arc more smoothly.
        s_range_m: keep only the slice between these arc lengths (m), closed at both cuts.

    Returns:
        ``trimesh.Trimesh``.
    """
    grid = geometry.cell_grid(max_cell_m=max_cell_m, s_range_m=s_range_m)
    return _quads_to_mesh(grid, grid.boundary_quads(SOLID, (OUTSIDE, CAVITY)))


def chamber_mesh(geometry: FingerGeometry, *, max_cell_m: float | tuple[float, float, float] = DEFAULT_MESH_CELL_M):
    """The chamber's internal faces (where the pressure acts) as a triangle mesh (m).

    Normals point out of the silicone, into the chamber; the pressure load on a face is
    ``-p * normal * area``. The surface is closed (the inlet is not modelled).
    """
    grid = geometry.cell_grid(max_cell_m=max_cell_m)
    return _quads_to_mesh(grid, grid.boundary_quads(SOLID, CAVITY))


def export_meshes(geometry: FingerGeometry, out_dir, *, stem: str = "finger") -> list:
    """Write the finger and its chamber faces as STL and OBJ into ``out_dir`` (metres).

    Returns:
        The written paths.
    """

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, mesh in ((stem, ribbed_mesh(geometry)), (f"{stem}_chamber", chamber_mesh(geometry))):
        for ext in ("stl", "obj"):
            path = out / f"{name}.{ext}"
            data = mesh.export(file_type=ext)
            atomic_write_bytes(path, data if isinstance(data, bytes) else data.encode())
            written.append(path)
    return written
