"""What a visualiser needs to draw the simulation: the TF tree, the robot description and terrain markers.

Pure: numpy arrays and plain dataclasses computed from (model, data, terrain) and the robot's URDF; the
``fill_*`` functions copy them into ROS messages (the message classes are imported by the caller), so
everything here is tested without DDS.

Frames (every name is a URDF link of the holosoma G1, whose MJCF bodies carry the same names and frames):

* ``world`` -> ``pelvis``: the base pose of the free joint (``qpos``), the simulation's ground truth.
* every other MuJoCo body with a joint: its pose relative to its parent body, from MuJoCo's forward
  kinematics of the current ``qpos`` (on a private MjData, so the simulator's data is never touched).
* fixed frames (``/tf_static``): MuJoCo bodies without a joint (the foot contact points) from the model, and
  the URDF's fixed links that are not MuJoCo bodies (head, logo, IMUs, hands, ...) from the URDF joints.

Quaternions are (w, x, y, z) in this module (MuJoCo's order); ROS messages get x, y, z, w.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from fly_g1_sim.robot import RobotAssetError, RobotParams, model_file, robot_params
from fly_g1_sim.terrain import TerrainInstance

WORLD_FRAME = "world"
FLOOR_RGBA = (0.55, 0.6, 0.65, 1.0)
"""Colour of the ground plane (MuJoCo's terrain floor colour)."""
RELIEF_RGBA = (0.6, 0.55, 0.45, 1.0)
"""Colour of boxes and the heightfield (MuJoCo's terrain relief colour)."""
FLOOR_THICKNESS = 0.02
"""(m) thickness of the box drawn for the ground plane; its top is the floor height."""
MARKER_NS = "terrain"


# ------------------------------------------------------------------------------------------- quaternions


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z), broadcast over leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion) of (..., 4) quaternions (w, x, y, z)."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (..., 3) vectors ``v`` by unit quaternions ``q`` (..., 4) (w, x, y, z)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def rpy_quat(rpy: tuple[float, float, float]) -> np.ndarray:
    """(4,) quaternion (w, x, y, z) of URDF roll-pitch-yaw (rad): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (0.5 * float(a) for a in rpy)
    qx = np.array([math.cos(r), math.sin(r), 0.0, 0.0])
    qy = np.array([math.cos(p), 0.0, math.sin(p), 0.0])
    qz = np.array([math.cos(y), 0.0, 0.0, math.sin(y)])
    return quat_mul(qz, quat_mul(qy, qx))


# ------------------------------------------------------------------------------------------- the URDF


def urdf_file(params: RobotParams | None = None) -> Path:
    """The robot's URDF, shipped beside its MJCF in the robot package (``g1_29dof.urdf``)."""
    path = model_file(params).with_suffix(".urdf")
    if not path.is_file():
        raise RobotAssetError(f"the robot package has no URDF beside its MJCF ({path} is missing)")
    return path


_MESH_FILENAME = re.compile(r'(<mesh\b[^>]*?\bfilename=")([^"]+)(")')


def robot_description(path: Path | None = None) -> str:
    """The URDF text with every relative mesh filename made an absolute ``file://`` URI (resolved against
    the URDF's directory at run time, so a visualiser on this machine finds the meshes)."""
    path = path or urdf_file()
    base = path.resolve().parent

    def absolute(m: re.Match[str]) -> str:
        name = m.group(2)
        if "://" in name:
            return m.group(0)
        target = Path(name) if Path(name).is_absolute() else base / name
        return m.group(1) + target.resolve().as_uri() + m.group(3)

    return _MESH_FILENAME.sub(absolute, path.read_text(encoding="utf-8"))


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: ``origin`` = child frame in the parent frame at zero angle."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    """(m) origin translation."""
    rpy: tuple[float, float, float]
    """(rad) origin roll, pitch, yaw."""
    axis: tuple[float, float, float]


def urdf_joints(urdf_xml: str) -> list[UrdfJoint]:
    """The joints of a URDF document, in document order."""

    def floats(el: ET.Element | None, key: str, default: str) -> tuple[float, float, float]:
        text = el.get(key, default) if el is not None else default
        a, b, c = (float(v) for v in text.split())
        return a, b, c

    out = []
    for j in ET.fromstring(urdf_xml).iter("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        origin = j.find("origin")
        out.append(
            UrdfJoint(
                name=j.get("name", ""),
                kind=j.get("type", ""),
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                xyz=floats(origin, "xyz", "0 0 0"),
                rpy=floats(origin, "rpy", "0 0 0"),
                axis=floats(j.find("axis"), "xyz", "1 0 0"),
            )
        )
    return out


# ------------------------------------------------------------------------------------------- TF tree


@dataclass(frozen=True)
class StaticTransform:
    """A fixed transform: ``child`` in ``parent`` at ``translation`` (3,) m, ``quat`` (4,) (w, x, y, z)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    quat: tuple[float, float, float, float]


class FrameTree:
    """The TF tree of the robot: moving frames from MuJoCo's body poses, fixed frames from model and URDF.

    ``parents[k] -> children[k]`` for k in range(n) are the moving transforms, in MuJoCo body order (every
    parent comes before its children); row 0 is ``world -> pelvis``.
    """

    def __init__(self, model: mujoco.MjModel, urdf_xml: str, params: RobotParams | None = None) -> None:
        """``model``: any compiled model of the robot (terrain geoms do not matter; ``qpos`` layout and
        body tree must be the simulator's). ``urdf_xml``: the robot's URDF text."""
        params = params or robot_params()
        self.model = model
        self.data = mujoco.MjData(model)
        root = model.body(params.pelvis_body).id
        base = model.joint(params.base_joint)
        b = int(base.qposadr[0])
        self._base_pos, self._base_quat = slice(b, b + 3), slice(b + 3, b + 7)
        moving = [i for i in range(1, model.nbody) if model.body_jntnum[i] > 0]
        if not moving or moving[0] != root:
            raise RobotAssetError(f"the first jointed body must be the pelvis '{params.pelvis_body}'")
        self.body_ids = np.array(moving, dtype=np.intp)
        self.parent_ids = model.body_parentid[self.body_ids].astype(np.intp)
        names = [model.body(i).name for i in range(model.nbody)]
        self.children = tuple(names[i] for i in moving)
        self.parents = (WORLD_FRAME, *(names[p] for p in self.parent_ids[1:]))
        static = [
            StaticTransform(
                names[model.body_parentid[i]],
                names[i],
                tuple(float(v) for v in model.body_pos[i]),
                tuple(float(v) for v in model.body_quat[i]),
            )
            for i in range(1, model.nbody)
            if model.body_jntnum[i] == 0 and model.body_parentid[i] != 0
        ]
        known = set(names)
        for j in urdf_joints(urdf_xml):
            if j.kind == "fixed" and j.child not in known:
                static.append(
                    StaticTransform(j.parent, j.child, j.xyz, tuple(float(v) for v in rpy_quat(j.rpy)))
                )
                known.add(j.child)
        self.static = tuple(static)
        self._child_rows = self.body_ids[1:]
        self._parent_rows = self.parent_ids[1:]

    @property
    def frames(self) -> tuple[str, ...]:
        """Every frame below ``world`` (moving, then fixed)."""
        return self.children + tuple(s.child for s in self.static)

    def transforms(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Moving transforms of the state ``qpos`` (nq,): translations (n, 3) m and quaternions (n, 4)
        (w, x, y, z), each the child frame in its parent frame; row 0 is the base pose itself."""
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        c, p = self._child_rows, self._parent_rows
        trans = np.empty((len(self.body_ids), 3))
        quat = np.empty((len(self.body_ids), 4))
        trans[0] = qpos[self._base_pos]
        quat[0] = qpos[self._base_quat]
        rot_p = d.xmat[p].reshape(-1, 3, 3)
        trans[1:] = np.einsum("nji,nj->ni", rot_p, d.xpos[c] - d.xpos[p])
        quat[1:] = quat_mul(quat_conj(d.xquat[p]), d.xquat[c])
        return trans, quat


# ------------------------------------------------------------------------------------------- terrain


@dataclass(frozen=True)
class MarkerSpec:
    """One terrain marker in ``world``: a box (``points`` None) of full size ``scale`` (3,) m centred at
    ``position`` (3,) m with orientation ``quat`` (w, x, y, z), or a triangle list (``points`` (3k, 3) m,
    identity pose, unit scale)."""

    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    points: np.ndarray | None = None


def heightfield_triangles(terrain: TerrainInstance) -> np.ndarray:
    """(6 (nrow-1)(ncol-1), 3) vertices (m) of the heightfield surface as a triangle list, each cell split
    along the diagonal (c, r)-(c+1, r+1) as MuJoCo triangulates it; empty without a heightfield."""
    hf = terrain.heightfield
    if hf is None:
        return np.zeros((0, 3))
    nrow, ncol = hf.data.shape
    xs = np.linspace(hf.x_min, hf.x_max, ncol)
    ys = np.linspace(hf.y_min, hf.y_max, nrow)
    gx, gy = np.meshgrid(xs, ys)  # (nrow, ncol)
    verts = np.stack([gx, gy, hf.top * hf.data.astype(np.float64)], axis=-1)
    v00, v10 = verts[:-1, :-1], verts[:-1, 1:]  # (r, c), (r, c+1)
    v01, v11 = verts[1:, :-1], verts[1:, 1:]  # (r+1, c), (r+1, c+1)
    tri = np.stack([v00, v10, v11, v00, v11, v01], axis=2)  # (nrow-1, ncol-1, 6, 3), counter-clockwise
    return tri.reshape(-1, 3)


def terrain_markers(terrain: TerrainInstance) -> list[MarkerSpec]:
    """The terrain as markers: the ground plane as a thin box, every box (stairs, blocks, ramps with their
    pitch) as a box, the heightfield as one triangle list."""
    gx0, gx1, gy0, gy1 = terrain.ground_extent
    out = [
        MarkerSpec(
            position=(0.5 * (gx0 + gx1), 0.5 * (gy0 + gy1), terrain.floor_z - 0.5 * FLOOR_THICKNESS),
            quat=(1.0, 0.0, 0.0, 0.0),
            scale=(gx1 - gx0, gy1 - gy0, FLOOR_THICKNESS),
            rgba=FLOOR_RGBA,
        )
    ]
    for box in terrain.boxes:
        out.append(
            MarkerSpec(
                position=tuple(float(v) for v in box.center),
                quat=(math.cos(0.5 * box.pitch), 0.0, math.sin(0.5 * box.pitch), 0.0),
                scale=tuple(2.0 * float(v) for v in box.half_size),
                rgba=RELIEF_RGBA,
            )
        )
    if terrain.heightfield is not None:
        out.append(
            MarkerSpec(
                position=(0.0, 0.0, 0.0),
                quat=(1.0, 0.0, 0.0, 0.0),
                scale=(1.0, 1.0, 1.0),
                rgba=RELIEF_RGBA,
                points=heightfield_triangles(terrain),
            )
        )
    return out


# ------------------------------------------------------------------------------------------- messages


def _set_transform(msg: Any, t: Any, q: Any) -> None:
    """Fill a geometry_msgs/Transform from translation (3,) and quaternion (w, x, y, z)."""
    tr, rot = msg.translation, msg.rotation
    tr.x, tr.y, tr.z = float(t[0]), float(t[1]), float(t[2])
    rot.w, rot.x, rot.y, rot.z = float(q[0]), float(q[1]), float(q[2]), float(q[3])


class TfPublisherCore:
    """Keeps one tf2_msgs/TFMessage of the moving frames and refills it per call (no allocation)."""

    def __init__(self, tree: FrameTree, tf_message_cls: Any, transform_stamped_cls: Any) -> None:
        self.tree = tree
        self.msg = tf_message_cls()
        items = []
        for parent, child in zip(tree.parents, tree.children, strict=True):
            ts = transform_stamped_cls()
            ts.header.frame_id, ts.child_frame_id = parent, child
            items.append(ts)
        self.msg.transforms = items
        self._items = self.msg.transforms

    def fill(self, qpos: np.ndarray, stamp: Any) -> Any:
        """The TFMessage of state ``qpos`` stamped ``stamp`` (builtin_interfaces/Time); returns it."""
        trans, quat = self.tree.transforms(qpos)
        for ts, t, q in zip(self._items, trans.tolist(), quat.tolist(), strict=True):
            ts.header.stamp = stamp
            tr, rot = ts.transform.translation, ts.transform.rotation
            tr.x, tr.y, tr.z = t
            rot.w, rot.x, rot.y, rot.z = q
        return self.msg


class TfCdrEncoder:
    """The /tf message of the moving frames as serialized CDR bytes, written straight into a template.

    The frame names never change, so the CDR layout (byte offsets of every stamp and float64) is fixed:
    it is found once by serializing a message whose fields hold unique sentinel values, and each call then
    copies the template and scatters the new numbers into it (no message objects, no Python-side
    conversion). ``encode`` returns bytes of the same layout as ``serialize_message`` of
    :meth:`TfPublisherCore.fill`'s message that deserialize to that message (alignment padding is whatever
    the template held: CDR leaves it undefined); rclpy publishers accept the bytes as they are.
    """

    _FIELDS = 7  # translation x, y, z, rotation x, y, z, w (the order of geometry_msgs/Transform)

    def __init__(self, tree: FrameTree, tf_message_cls: Any, transform_stamped_cls: Any) -> None:
        from fly_g1_sim.bridge import serialize

        self.tree = tree
        n = len(tree.children)
        probe = TfPublisherCore(tree, tf_message_cls, transform_stamped_cls)
        values = 1.0e6 + 0.123456789 + np.arange(n * self._FIELDS, dtype=np.float64).reshape(n, self._FIELDS)
        for k, (ts, v) in enumerate(zip(probe.msg.transforms, values, strict=True)):
            ts.header.stamp.sec, ts.header.stamp.nanosec = 0x5EC0_0000 + k, 0x0A50_0000 + k
            tr, rot = ts.transform.translation, ts.transform.rotation
            tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = (float(a) for a in v)
        raw = serialize(probe.msg)
        if raw[:2] != b"\x00\x01":
            raise RuntimeError("expected little-endian CDR (encapsulation 0x0001)")

        def offset(token: bytes) -> int:
            at = raw.find(token)
            if at < 0 or raw.find(token, at + 1) >= 0:
                raise RuntimeError("CDR template: a sentinel is missing or not unique")
            return at

        f_off = np.array([[offset(np.float64(v).tobytes()) for v in row] for row in values])
        sec_off = np.array([offset(np.int32(0x5EC0_0000 + k).tobytes()) for k in range(n)])
        ns_off = np.array([offset(np.uint32(0x0A50_0000 + k).tobytes()) for k in range(n)])
        self._template = np.frombuffer(raw, dtype=np.uint8).copy()
        self._float_idx = (f_off[:, :, None] + np.arange(8)).reshape(-1)
        self._stamp_idx = np.concatenate(
            [(sec_off[:, None] + np.arange(4)), (ns_off[:, None] + np.arange(4))], 1
        )
        self._stamp_idx = self._stamp_idx.reshape(-1)
        self._values = np.empty((n, self._FIELDS))
        self._stamp = np.empty(2, dtype=np.uint32)

    def encode(self, qpos: np.ndarray, sec: int, nanosec: int) -> bytes:
        """CDR bytes of the tf2_msgs/TFMessage of state ``qpos`` (nq,) stamped ``sec``, ``nanosec``."""
        trans, quat = self.tree.transforms(qpos)
        v = self._values
        v[:, :3] = trans
        v[:, 3:6] = quat[:, 1:]
        v[:, 6] = quat[:, 0]
        out = self._template.copy()
        out[self._float_idx] = v.view(np.uint8).reshape(-1)
        self._stamp[0] = np.int32(sec).view(np.uint32)
        self._stamp[1] = nanosec
        out[self._stamp_idx] = np.tile(self._stamp.view(np.uint8), len(trans))
        return out.tobytes()


def static_tf_message(tree: FrameTree, tf_message_cls: Any, transform_stamped_cls: Any, stamp: Any) -> Any:
    """A tf2_msgs/TFMessage of the tree's fixed frames, stamped ``stamp``."""
    msg = tf_message_cls()
    items = []
    for s in tree.static:
        ts = transform_stamped_cls()
        ts.header.stamp = stamp
        ts.header.frame_id, ts.child_frame_id = s.parent, s.child
        _set_transform(ts.transform, s.translation, s.quat)
        items.append(ts)
    msg.transforms = items
    return msg


def marker_array_message(
    specs: list[MarkerSpec], marker_array_cls: Any, marker_cls: Any, point_cls: Any, stamp: Any
) -> Any:
    """A visualization_msgs/MarkerArray: a DELETEALL (clears a previous terrain), then one marker per spec
    (namespace ``terrain``, ids 0.., frame ``world``)."""
    clear = marker_cls()
    clear.action = marker_cls.DELETEALL
    clear.header.frame_id, clear.ns = WORLD_FRAME, MARKER_NS
    markers = [clear]
    for k, s in enumerate(specs):
        m = marker_cls()
        m.header.frame_id, m.header.stamp, m.ns, m.id = WORLD_FRAME, stamp, MARKER_NS, k
        m.action = marker_cls.ADD
        m.type = marker_cls.CUBE if s.points is None else marker_cls.TRIANGLE_LIST
        p, q = m.pose.position, m.pose.orientation
        p.x, p.y, p.z = (float(v) for v in s.position)
        q.w, q.x, q.y, q.z = (float(v) for v in s.quat)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in s.scale)
        m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in s.rgba)
        m.frame_locked = False
        if s.points is not None:
            pts = []
            for x, y, z in s.points.tolist():
                pt = point_cls()
                pt.x, pt.y, pt.z = x, y, z
                pts.append(pt)
            m.points = pts
        markers.append(m)
    out = marker_array_cls()
    out.markers = markers
    return out
