"""Where the 3-D view's camera stands: a direction from the sled, and a distance that frames it.

What a view frames is the box of the sled and its rails (``StructureGeometry.bounds``), in basic
axes: nose at +x, the right rail on the −y side, up +z. The older views (3/4, Front, Side, Top) look
at the box's centre from their direction, ``VIEW_DISTANCE`` × the model's size away as they always
did, or farther where the box would not fit the view's frustum (vertical field of view ``fov``,
width/height ``aspect``, with a margin).

"Aft 3/4" is the 3-D ride's opening view: from behind the sled, on its left, above, looking
downtrack, ``RIDE_DISTANCE`` × the size away (or farther, where the box needs it), centred on the
picture (``framing``: seen from near a corner, a box's centre is not the middle of its picture).
The older "3/4" view looks from the right side, and the sled's side walls hide the left rail's
slippers from it; from aft-left and high up, the deck hides the far (right) rail's forward slipper.
So the elevation is the highest of ``AFT_ELEVATIONS`` from which the line of sight to every
slipper's marker crosses no panel (on the bundled sled: 15°), else the lowest.
"""

from __future__ import annotations

import numpy as np

# Camera directions (from the centre of the framed box) of the view buttons. "Top" is tilted a hair
# off the vertical: looking straight down the up axis leaves the orbit undefined.
AFT_AZIMUTH = 30.0  # degrees: the aft view's bearing left of the track's axis
AFT_ELEVATIONS = (30.0, 25.0, 20.0, 15.0, 12.0, 10.0, 8.0, 6.0)  # degrees above the rail plane, tried in turn


def aft_direction(elevation: float, azimuth: float = AFT_AZIMUTH) -> tuple[float, float, float]:
    """From behind (−x), on the left (+y), ``elevation`` degrees above: the camera then looks downtrack."""
    a, e = np.radians(azimuth), np.radians(elevation)
    return (-np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e))


VIEWS = {
    "3/4": (0.35, -1.15, 0.5),
    "Aft 3/4": aft_direction(AFT_ELEVATIONS[0]),  # lowered where a panel would hide a slipper (pose)
    "Front": (1.0, 0.0, 0.0),
    "Side": (0.0, -1.0, 0.0),
    "Top": (0.0, -0.02, 1.0),
}
RIDE_VIEW = "Aft 3/4"
VIEW_DISTANCE = 1.3  # × the model's size: how far the older views stand (at least)
RIDE_DISTANCE = 1.0  # × the model's size: the aft view's least distance (nearer, the near end swells)
FOV = np.radians(75.0)  # viser's (three.js's) default vertical field of view
ASPECT = 0.8  # width/height of a 3-D view beside the 560 px panel column, when the browser has not said
MARGIN = 1.1  # the box fills at most 1/MARGIN of the view's half-width and half-height
UP = np.array([0.0, 0.0, 1.0])
MARKER_TOP = 0.015  # × the model's size: a slipper marker's radius (web.ride_animation draws 3 % across)


def camera_axes(direction) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors of a camera looking back along ``direction``, z up."""
    forward = -np.asarray(direction, dtype=float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, UP)
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def box_corners(lo, hi) -> np.ndarray:
    """The eight corners (8, 3) of the axis-aligned box from ``lo`` to ``hi``."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def fit_distance(lo, hi, direction, *, fov: float = FOV, aspect: float = ASPECT, margin: float = MARGIN) -> float:
    """The least distance from the box's centre, along ``direction``, at which the whole box is in view.

    A corner at q from the centre, seen from distance D, lies at depth D + q·f and at q·r, q·u across:
    it is in view when |q·r| ≤ tan(fov_x/2)·depth and |q·u| ≤ tan(fov/2)·depth — one bound on D per
    corner and side, of which the largest holds for all.
    """
    forward, right, up = camera_axes(direction)
    center = 0.5 * (np.asarray(lo, dtype=float) + np.asarray(hi, dtype=float))
    q = box_corners(lo, hi) - center
    tan_y = np.tan(0.5 * fov) / margin
    tan_x = tan_y * aspect
    depth_needed = np.maximum(np.abs(q @ right) / tan_x, np.abs(q @ up) / tan_y)
    return float(np.max(depth_needed - q @ forward))


def framing(lo, hi, direction, *, nearest: float = 0.0, fov: float = FOV, aspect: float = ASPECT,
            margin: float = MARGIN):  # fmt: skip
    """(position, look_at) of the nearest camera looking back along ``direction`` whose view holds the
    whole box, centred: its corners reach as far left as right and as far up as down; never nearer
    than ``nearest`` to the box's centre's plane (a close camera's perspective swells the near end).

    With the camera at P = c + a·r + b·u − s·f (c the box's centre, f r u the camera's axes), a corner
    at q from c is in view when |q·r − a| ≤ t_x (q·f + s), and likewise up. Over the corners that
    is A − t_x s ≤ a ≤ B + t_x s with A = max(q·r − t_x q·f), B = min(q·r + t_x q·f): the least s is
    (A − B)/(2 t_x), the larger of the two axes' holds, and then a and b centre the picture. The
    camera looks at c + a·r + b·u, the point of its axis nearest the box's centre (the orbit's).
    """
    forward, right, up = camera_axes(direction)
    center = 0.5 * (np.asarray(lo, dtype=float) + np.asarray(hi, dtype=float))
    q = box_corners(lo, hi) - center
    tan_y = np.tan(0.5 * fov) / margin
    axes = ((q @ right, tan_y * aspect), (q @ up, tan_y))
    fits = ((np.max(a - t * (q @ forward)) - np.min(a + t * (q @ forward))) / (2.0 * t) for a, t in axes)
    s = max(nearest, *fits)
    depth = q @ forward + s
    a, b = (_centred(across, depth) for across, _ in axes)
    target = center + a * right + b * up
    return target - s * forward, target


def _centred(across: np.ndarray, depth: np.ndarray) -> float:
    """The offset o across the view's axis at which the corners' tangents (across − o)/depth reach as
    far either way: their largest plus their smallest decreases with o, so bisect for its zero."""
    low, high = float(across.min()), float(across.max())
    for _ in range(100):
        o = 0.5 * (low + high)
        tangents = (across - o) / depth
        low, high = (o, high) if tangents.max() + tangents.min() > 0 else (low, o)
    return 0.5 * (low + high)


def marker_points(positions, size: float) -> np.ndarray:
    """(2S, 3): each slipper's point and the top of its marker, 1.5 % of the model's size above it
    (the floor panel the slipper sits in hides the marker's lower half): what must stay in sight."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    lifts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, MARKER_TOP * size]])
    return (positions[:, None, :] + lifts).reshape(-1, 3)


def hidden(position, points, triangles) -> np.ndarray:
    """(P,) True where the segment from ``position`` to a point of ``points`` (P, 3) crosses one of
    ``triangles`` (T, 3, 3) before it reaches the point (Möller–Trumbore, for every pair at once)."""
    points, triangles = np.asarray(points, dtype=float), np.asarray(triangles, dtype=float)
    if not len(points) or not len(triangles):
        return np.zeros(len(points), dtype=bool)
    a, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    ray = points[:, None, :] - np.asarray(position, dtype=float)  # (P, 1, 3): t = 1 at the point
    p = np.cross(ray, e2)
    det = np.einsum("tk,ptk->pt", e1, p)
    inv = np.where(np.abs(det) > 1e-12, 1.0 / np.where(det == 0.0, 1.0, det), 0.0)
    s = np.asarray(position, dtype=float) - a
    u = np.einsum("tk,ptk->pt", s, p) * inv
    q = np.cross(s, e1)
    v = np.einsum("ptk,tk->pt", ray, q) * inv
    t = np.einsum("tk,tk->t", e2, q) * inv
    # t < 1 − 10⁻³: a panel through the point itself (the slipper's own grid) does not hide it
    crossing = (inv != 0.0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9) & (t < 1 - 1e-3)
    return crossing.any(axis=1)


def pose(
    lo, hi, view: str, *, size: float, fov: float = FOV, aspect: float = ASPECT, triangles=(), slippers=()
) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) of the camera that frames the box ``lo``–``hi`` from ``VIEWS[view]``;
    ``size``: the model's size, which sets the older views' least distance. For the aft view,
    ``triangles`` (the model's panels) and ``slippers`` (their points) set the elevation (module
    docstring)."""
    nearest = (RIDE_DISTANCE if view == RIDE_VIEW else VIEW_DISTANCE) * size
    if view != RIDE_VIEW:
        center = 0.5 * (np.asarray(lo, dtype=float) + np.asarray(hi, dtype=float))
        direction = np.asarray(VIEWS[view], dtype=float)
        distance = max(nearest, fit_distance(lo, hi, direction, fov=fov, aspect=aspect))
        return center + distance * direction / np.linalg.norm(direction), center
    for elevation in AFT_ELEVATIONS:
        position, target = framing(lo, hi, aft_direction(elevation), nearest=nearest, fov=fov, aspect=aspect)
        if not hidden(position, slippers, triangles).any():
            break
    return position, target
