"""Fringe-coloured surfaces for the scene, as glTF meshes, drawn in the legend's colours.

viser's simple mesh has one colour per mesh; a fringe plot needs a colour per vertex (a nodal
quantity: displacement) or per element (an element quantity: strain-energy density). Both go
to the browser as a binary glTF with a COLOR_0 attribute, which three.js's loader renders with
vertex colours. Shell normals in a deck point whichever way the mesher left them, so the
material is double-sided, and unlit (``unlit_glb``): a fringe's colour is its value, which
lighting would shade away — the element outlines drawn over it give the shape.

What the browser does to a vertex colour (measured in headless Chromium, viser 1.1): glTF
defines COLOR_0 as *linear* RGB, and viser's canvas (react-three-fiber's defaults) tone-maps
every material with ACES Filmic before encoding to sRGB. The colour map's sRGB bytes sent as
they are came out washed out — the legend's (70, 95, 226) drew as (165, 180, 221). ``display_linear``
inverts both steps (sRGB decoding, then three.js's ACES fit, exposure 1), so a surface shows
exactly the legend's colour; the result lies outside [0, 1] for saturated colours, which a float
COLOR_0 carries and three.js does not clamp. Lines (viser's line segments take 8-bit colours only)
get the same correction clipped to [0, 1] (``line_colors``): close, not exact, for saturated colours.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import trimesh
from trimesh.visual.material import PBRMaterial
from trimesh.visual.texture import TextureVisuals

_MATERIAL = PBRMaterial(doubleSided=True, metallicFactor=0.0, roughnessFactor=0.9, baseColorFactor=[255] * 4)


def nodal_fringe(vertices: np.ndarray, triangles: np.ndarray, rgb: np.ndarray) -> trimesh.Trimesh:
    """Surface coloured per vertex: ``rgb`` (n_vertices, 3) uint8."""
    return _mesh(np.asarray(vertices, dtype=np.float32), np.asarray(triangles), np.asarray(rgb, dtype=np.uint8))


def element_fringe(vertices: np.ndarray, triangles: np.ndarray, face_rgb: np.ndarray) -> trimesh.Trimesh:
    """Surface coloured per triangle: ``face_rgb`` (n_triangles, 3) uint8 (vertices are unshared so
    neighbouring elements keep their own colours instead of blending)."""
    tri = np.asarray(triangles)
    corners = np.asarray(vertices, dtype=np.float32)[tri.ravel()]
    faces = np.arange(len(corners)).reshape(-1, 3)
    return _mesh(corners, faces, np.repeat(np.asarray(face_rgb, dtype=np.uint8), 3, axis=0))


def _mesh(vertices: np.ndarray, faces: np.ndarray, rgb: np.ndarray) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    visual = TextureVisuals(material=_MATERIAL)
    rgba = np.concatenate([rgb, np.full((len(rgb), 1), 255, dtype=np.uint8)], axis=1)
    visual.vertex_attributes["color"] = rgba
    mesh.visual = visual
    return mesh


def segment_fringe(points: np.ndarray, rgb: np.ndarray, width: float) -> trimesh.Trimesh:
    """Line elements as fringe-coloured ribbons: each segment of ``points`` (L, 2, 3) two crossed
    quads ``width`` wide (scene units), one colour per segment ``rgb`` (L, 3) uint8 — a mesh, so it
    shows its colour exactly where a line (8-bit colours, tone-mapped) cannot."""
    p = np.asarray(points, dtype=float).reshape(-1, 2, 3)
    axis = p[:, 1] - p[:, 0]
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = axis / np.where(length > 0, length, 1.0)
    helper = np.where(np.abs(axis[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[0.0, 1.0, 0.0]])
    n1 = np.cross(axis, helper)
    n1 /= np.maximum(np.linalg.norm(n1, axis=1, keepdims=True), 1e-30)
    n2 = np.cross(axis, n1)
    corners = []
    for n in (n1, n2):
        h = 0.5 * width * n
        corners += [p[:, 0] - h, p[:, 0] + h, p[:, 1] + h, p[:, 1] - h]
    vertices = np.stack(corners, axis=1).reshape(-1, 3)  # 8 per segment
    base = 8 * np.arange(len(p))[:, None]
    quad = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    faces = (base[:, None, :] + quad[None]).reshape(-1, 3)
    return _mesh(vertices.astype(np.float32), faces, np.repeat(np.asarray(rgb, dtype=np.uint8), 8, axis=0))


def segment_points(xyz: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(L, 2, 3) end points of grid-index pairs, the layout viser's line segments take."""
    return np.asarray(xyz, dtype=np.float32)[np.asarray(segments).reshape(-1, 2)]


def unlit_glb(mesh: trimesh.Trimesh) -> bytes:
    """The mesh as binary glTF, its material marked KHR_materials_unlit — three.js then draws it with
    a MeshBasicMaterial, no lighting: what a fringe plot wants, and a fraction of a lit material's
    cost per pixel, which decides the frame rate when WebGL runs in software — and its vertex colours
    (the uint8 sRGB of ``nodal_fringe``/``element_fringe``) as float COLOR_0 corrected by
    ``display_linear``, so that the browser shows them as the legend does."""
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float32)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.uint32)
    rgb = np.asarray(mesh.visual.vertex_attributes["color"])[:, :3]
    colors = np.ascontiguousarray(display_linear(rgb), dtype=np.float32)
    blobs = [vertices.tobytes(), colors.tobytes(), faces.tobytes()]
    offsets = np.cumsum([0] + [len(b) for b in blobs])
    vec3 = {"componentType": 5126, "type": "VEC3"}  # float32
    tree = {
        "asset": {"version": "2.0", "generator": "sledyne web.surfaces"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [
            {
                "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0},
                "doubleSided": True,
                "extensions": {"KHR_materials_unlit": {}},
            }
        ],
        "extensionsUsed": ["KHR_materials_unlit"],
        "buffers": [{"byteLength": int(offsets[-1])}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": int(offsets[i]), "byteLength": len(b)} for i, b in enumerate(blobs)
        ],
        "accessors": [
            {"bufferView": 0, "count": len(vertices), **vec3,
             "min": vertices.min(axis=0).tolist() if len(vertices) else [0.0] * 3,
             "max": vertices.max(axis=0).tolist() if len(vertices) else [0.0] * 3},
            {"bufferView": 1, "count": len(colors), **vec3},
            {"bufferView": 2, "count": int(faces.size), "componentType": 5125, "type": "SCALAR"},  # uint32
        ],
    }  # fmt: skip
    chunk = json.dumps(tree, separators=(",", ":")).encode()
    chunk += b" " * (-len(chunk) % 4)  # chunks are 4-byte aligned, JSON padded with spaces
    binary = b"".join(blobs)
    binary += b"\0" * (-len(binary) % 4)
    length = 12 + 8 + len(chunk) + 8 + len(binary)
    return (
        struct.pack("<III", 0x46546C67, 2, length)  # "glTF", version 2
        + struct.pack("<II", len(chunk), 0x4E4F534A)  # "JSON"
        + chunk
        + struct.pack("<II", len(binary), 0x004E4942)  # "BIN"
        + binary
    )


# three.js's ACES Filmic fit (src/renderers/shaders/ShaderChunk/tonemapping_pars_fragment.glsl.js),
# row-major here: out = M @ rgb.
_ACES_IN = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
_ACES_OUT = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])
_ACES_EXPOSURE = 1.0  # WebGLRenderer.toneMappingExposure; viser leaves it at 1


def srgb_to_linear(s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=float)
    return np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, dtype=float), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def _rrt_odt(v: np.ndarray) -> np.ndarray:
    return (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)


def _rrt_odt_inverse(y: np.ndarray) -> np.ndarray:
    # y = (v² + a v − b) / (c v² + d v + e)  ⇒  (c y − 1) v² + (d y − a) v + (e y + b) = 0, the root ≥ 0
    a, b, c, d, e = 0.0245786, 0.000090537, 0.983729, 0.4329510, 0.238081
    qa, qb, qc = c * y - 1.0, d * y - a, e * y + b
    return (-qb - np.sqrt(np.maximum(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)


def displayed(linear: np.ndarray) -> np.ndarray:
    """The sRGB (0–1) the browser shows for a linear vertex colour: ACES Filmic, then sRGB encoding."""
    v = np.asarray(linear, dtype=float) * _ACES_EXPOSURE / 0.6
    return linear_to_srgb(_rrt_odt(v @ _ACES_IN.T) @ _ACES_OUT.T)


def display_linear(rgb: np.ndarray) -> np.ndarray:
    """(n, 3) float linear vertex colours that the browser shows as ``rgb`` (uint8 sRGB): the inverse
    of ``displayed``. Pure white has no finite inverse (ACES approaches it asymptotically), so the
    target is capped at 254.5/255, half a step below."""
    target = np.minimum(np.asarray(rgb, dtype=float), 254.5) / 255.0
    x = np.linalg.solve(_ACES_OUT, srgb_to_linear(target).reshape(-1, 3).T).T
    x = np.linalg.solve(_ACES_IN, _rrt_odt_inverse(x).T).T
    return (x * 0.6 / _ACES_EXPOSURE).reshape(np.shape(rgb))


def line_colors(rgb) -> np.ndarray:
    """uint8 colours for viser's line segments (also tone-mapped, but 8-bit: clipped to [0, 1]) that
    the browser shows as close to ``rgb`` as 8 bits allow — exact for greys and unsaturated colours."""
    rgb = np.asarray(rgb)
    return np.round(255 * np.clip(display_linear(rgb), 0.0, 1.0)).astype(np.uint8)
