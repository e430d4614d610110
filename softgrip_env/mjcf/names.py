"""Canonical names of model elements: the only place that spells them.

Other modules, tests and users look elements up through these functions, never by index.
"""

from __future__ import annotations

BALL = "ball"
"""Body (and geom) of the ball or object."""
BALL_GEOM = "ball_geom"
BALL_FREEJOINT = "ball_free"
MOUNT = "mount"
"""Body of the mounting plate (moves on ``mount_slide`` in the lifting scene)."""
MOUNT_GEOM = "mount_plate"
MOUNT_SLIDE = "mount_slide"
MOUNT_LIFT = "mount_lift"
"""Position actuator of the mount in the lifting scene (ctrl: height above its start, m)."""
BASE_PLATE = "base_plate"
FLOOR = "floor"
CAMERAS = ("front", "side", "closeup")
"""Named cameras in every scene."""


def finger_body(i: int) -> str:
    """Body whose frame is finger ``i``'s finger frame (fixed to the mount)."""
    return f"finger{i}"


def finger_prefix(i: int) -> str:
    """Prefix of every element name of finger ``i`` (the rod's elements get it when they are attached)."""
    return f"{finger_body(i)}_"


def link_body(i: int, j: int) -> str:
    return f"finger{i}_link{j}"


def link_geom(i: int, j: int) -> str:
    return f"finger{i}_link{j}_collision"


def link_visual(i: int, j: int) -> str:
    return f"finger{i}_link{j}_visual"


def chain_root_body(i: int) -> str:
    """Body of the chain finger's root piece, fixed to the mount (hinges at the segments' midpoints)."""
    return f"finger{i}_root_piece"


def chain_root_geom(i: int) -> str:
    return f"finger{i}_root_piece_collision"


def chain_root_visual(i: int) -> str:
    return f"finger{i}_root_piece_visual"


def hinge(i: int, j: int) -> str:
    return f"finger{i}_hinge{j}"


def bend_tendon(i: int) -> str:
    """Fixed tendon whose length is finger ``i``'s bend measure (rad)."""
    return f"finger{i}_bend"


def pressure_actuator(i: int) -> str:
    """Chamber-pressure actuator of finger ``i`` (ctrl in Pa)."""
    return f"finger{i}_pressure"


def tip_site(i: int) -> str:
    """Site on finger ``i``'s tip material point (the point the FEM also reports)."""
    return f"finger{i}_tip"


def root_site(i: int) -> str:
    """Site at finger ``i``'s frame origin (root of the inner face), fixed to the mount."""
    return f"finger{i}_root"


def rod_flex(i: int) -> str:
    """Name of finger ``i``'s flexcomp in the rod model."""
    return f"finger{i}_rod"


def rod_base_body(i: int) -> str:
    """Body of rod finger ``i`` that holds the flexcomp and its two pinned vertices (fixed to the finger frame)."""
    return f"finger{i}_rodbase"


def rod_vertex_body(i: int, k: int) -> str:
    """Body of vertex ``k`` of rod finger ``i`` (flexcomp names them ``<flex>_<k>``)."""
    return f"{rod_flex(i)}_{k}"


def rod_vertex_joint(i: int, k: int, axis: str) -> str:
    """Slide joint of vertex ``k`` of rod finger ``i`` along ``axis`` (``"x"``, ``"y"`` or ``"z"``)."""
    return f"{rod_vertex_body(i, k)}_{axis}"


def rod_edge_equality(i: int) -> str:
    """Edge-length equality constraint of rod finger ``i``."""
    return f"{rod_flex(i)}_edges"


def rod_cap_body(i: int) -> str:
    """Rigid tip cap of rod finger ``i``."""
    return f"finger{i}_tipcap"


def rod_cap_visual(i: int) -> str:
    """Visual geom (the tip's ribbed mesh) of rod finger ``i``'s tip cap."""
    return f"finger{i}_tipcap_visual"


ROD_CAP_MESH = "rod_tipcap"
"""Mesh asset of the rod finger's rigid tip cap (its ribbed slice), shared by the fingers."""


FLEX_LAYERS = ("base", "top")
"""The flex finger's two layers: the strain-limiting base and the chambered top."""


def flex_solid(i: int, layer: str) -> str:
    """Name of the flexcomp of layer ``layer`` (:data:`FLEX_LAYERS`) of flex finger ``i``."""
    if layer not in FLEX_LAYERS:
        raise ValueError(f"layer={layer!r} is invalid: valid values are {FLEX_LAYERS}")
    return f"finger{i}_flex{layer}"


def flex_base_body(i: int) -> str:
    """Body of flex finger ``i`` that holds the flexcomps and their pinned root nodes (fixed to the finger frame)."""
    return f"finger{i}_flexroot"


def flex_node_body(i: int, layer: str, ix: int, iy: int, iz: int) -> str:
    """Body of interpolation node ``(ix, iy, iz)`` of layer ``layer`` of flex finger ``i`` (flexcomp names
    them ``<flex>_<ix>_<iy>_<iz>``)."""
    return f"{flex_solid(i, layer)}_{ix}_{iy}_{iz}"


def flex_node_joint(i: int, layer: str, ix: int, iy: int, iz: int, axis: str) -> str:
    """Slide joint of node ``(ix, iy, iz)`` of layer ``layer`` of flex finger ``i`` along ``axis``
    (``"x"``, ``"y"`` or ``"z"``)."""
    return f"{flex_node_body(i, layer, ix, iy, iz)}_{axis}"


def flex_cap_body(i: int) -> str:
    """Rigid distal cap of flex finger ``i``, which carries the flex's tip-end nodes."""
    return f"finger{i}_flexcap"


def flex_cap_joint(i: int, kind: str) -> str:
    """Joint ``kind`` of flex finger ``i``'s cap: slides ``"x"``, ``"y"``, ``"z"``, hinges ``"rx"``, ``"rz"``
    (the bend hinge about -y is :func:`hinge` ``(i, 0)``)."""
    return f"{flex_cap_body(i)}_{kind}"


def flex_cap_visual(i: int) -> str:
    """Visual geom (the distal cap's ribbed mesh) of flex finger ``i``."""
    return f"finger{i}_flexcap_visual"


FLEX_CAP_MESH = "flex_tipcap"
"""Mesh asset of the flex finger's rigid distal cap (its ribbed slice), shared by the fingers."""


def pad_geom(i: int) -> str:
    """Collision geom of finger ``i``'s fingertip pad."""
    return f"finger{i}_pad"


def pad_visual(i: int) -> str:
    """Visual geom of finger ``i``'s fingertip pad."""
    return f"finger{i}_pad_visual"


def pad_probe_geom(i: int) -> str:
    """Temporary sphere that touches finger ``i``'s pad while the builder measures its inverse weight."""
    return f"finger{i}_pad_probe"


def link_mesh(j: int) -> str:
    """Mesh asset with the chain's ``j``-th ribbed slice from the root (shared by all fingers): link
    ``j``'s, or with hinges at the segments' midpoints, the root piece's (0) and link ``j - 1``'s."""
    return f"finger_slice{j}"


def contact_sensor(i: int) -> str:
    """Contact sensor: net force of finger ``i`` on the object (found, force xyz in the world frame)."""
    return f"finger{i}_object_contact"


def object_normal_sensor(i: int) -> str:
    """Contact sensor the tasks add: normal forces of finger ``i``'s strongest contacts with the object (N)."""
    return f"finger{i}_object_normal"


def gap_sensor(i: int) -> str:
    """Contact sensor: distance of finger ``i``'s closest contact with the object (found, dist; m)."""
    return f"finger{i}_object_gap"
