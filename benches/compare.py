#!/usr/bin/env python3
"""kt's simulator side by side with MuJoCo and PyBullet, on the scenes of `kt bench`.

Two rows of kt's benchmarks are rebuilt in MuJoCo and PyBullet and timed the same way:

* "physics step, 20 boxes resting on the table" (`world_benchmarks` in harness/src/bench.rs):
  20 cubes of 4 cm and 50 g in a 5 x 4 grid on the table, the UR5 + Robotiq 2F-85 at its home
  configuration, dt 1/240 s; 240 steps to settle, then `--steps` steps timed.
* "4-view 128x128 RGB-D frame, readback included" (`render_benchmarks`): the scene of
  `scenarios::render_scene(0)` (robot, table, floor, three coloured blocks) seen by RLBench's
  four cameras (`rlbench_cameras` in harness/src/camera.rs); a frame is four RGB images plus four
  depth maps in metres read back into NumPy arrays, after a physics step that is not timed; the
  median frame is reported. MuJoCo is timed
  twice: through mujoco.Renderer, which draws depth in a render of its own, and with one draw
  per view read back as RGB and depth together (what kt and PyBullet do).

kt's own numbers come from running `kt bench world` and `kt bench render` as subprocesses; the
MuJoCo and PyBullet scenes are built here from the same constants and URDF files. Repeats are
interleaved (kt, MuJoCo, PyBullet, then again) so that a slow spell of the machine hits every
engine alike; the table reports the median of the repeats and the ratio other / kt (above 1:
kt is faster). Run it on an otherwise idle machine.

Install (Python 3.11 or later):
    python3 -m pip install -r benches/requirements.txt
Run from the repository root, after `cargo build --release`:
    python3 benches/compare.py [--kt target/release/kt] [--steps 2400] [--frames 100]
                               [--repeats 3] [--json results.json]

MuJoCo renders through OpenGL: MUJOCO_GL is honoured if set; otherwise EGL is tried first (on a
machine without a GPU, Mesa's llvmpipe through libegl-mesa0 and libgl1-mesa-dri) and OSMesa
(Debian's libosmesa6) second. If neither works, the MuJoCo rendering row says why.
"""

import argparse
import datetime
import importlib.metadata
import importlib.util
import json
import math
import os
import platform
import statistics
import struct
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# mujoco and pybullet are imported where they are used: mujoco reads MUJOCO_GL once, when it is
# first imported, and main() picks the OpenGL backend before that.

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"

# ---------------------------------------------------------------------------------------------
# The scenes, as harness/src defines them. Each constant names where it comes from, so that a
# change there can be carried over here.
# ---------------------------------------------------------------------------------------------

DT = 1.0 / 240.0  # WorldConfig::default().dt (world.rs)
GRAVITY = -9.81  # World::new (world.rs)
TABLE_TOP = 0.752  # world::TABLE_TOP
TABLE_HALF = (0.8, 0.9, 0.02)  # World::new: table top box, its top face at TABLE_TOP
TABLE_CENTRE = (0.2, 0.0, TABLE_TOP - TABLE_HALF[2])
TABLE_FRICTION = 0.8
TABLE_RGBA = (0.62, 0.5, 0.38, 1.0)
FLOOR_HALF = (5.0, 5.0, 0.05)  # World::new: floor box, its top face at z = 0
FLOOR_CENTRE = (0.0, 0.0, -0.05)
FLOOR_FRICTION = 0.5  # rapier's default collider friction: the floor sets none
FLOOR_RGBA = (0.45, 0.45, 0.48, 1.0)
ARM_FRICTION = 0.6  # World::new: robot links (the finger pads have 1.5; nothing touches them here)
OBJECT_FRICTION = 0.8  # ObjectSpec::cuboid
DEFAULT_RGBA = (0.7, 0.7, 0.7, 1.0)  # urdf.rs: a visual without a colour

BASE_POSITION = (-0.28, 0.0, TABLE_TOP)  # robot::default_base_pose
HOME_TCP_POSITION = (0.1, 0.0, 1.3)  # Robot::assemble: the home tool pose, pointing down
NOMINAL_Q = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)  # IK reference

PHYSICS_BOXES = 20  # world_benchmarks (bench.rs)
PHYSICS_BOX_HALF = 0.02
PHYSICS_BOX_MASS = 0.05
PHYSICS_BOX_RGBA = (0.2, 0.5, 0.8, 1.0)
PHYSICS_SETTLE_STEPS = 240
KT_PHYSICS_STEPS = 2400  # fixed in world_benchmarks

BLOCK_HALF = 0.02  # scenarios::BLOCK_HALF; render_scene's blocks weigh 0.05 kg
BLOCK_COLOURS = ((0.85, 0.1, 0.1, 1.0), (0.1, 0.7, 0.2, 1.0), (0.15, 0.3, 0.9, 1.0))
RENDER_SETTLE_STEPS = 10  # render_scene

KT_PHYSICS_ROW = "physics step, 20 boxes resting on the table"
KT_RENDER_ROW = "4-view {size}x{size} RGB-D frame, readback included"


# ---------------------------------------------------------------------------------------------
# Rigid transforms: 4x4 matrices; quaternions are (w, x, y, z) unless a name says xyzw.
# ---------------------------------------------------------------------------------------------


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def axis_angle(axis, angle):
    """Rotation matrix of `angle` about the unit vector `axis` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def transform(rotation=None, translation=(0.0, 0.0, 0.0)):
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def quat_wxyz(r):
    """Unit quaternion of a rotation matrix (Shepperd's method: stable for every angle)."""
    m = r
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2 * math.sqrt(1 + tr)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2 * math.sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2 * math.sqrt(1 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2 * math.sqrt(1 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    return np.array(q) / np.linalg.norm(q)


def xyzw(q_wxyz):
    return (q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0])


def rotation_error(target, actual):
    """Rotation vector taking `actual` to `target` (both 3x3), for the IK residual."""
    r = target @ actual.T
    angle = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))
    vee = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return vee if angle < 1e-9 else vee * angle / math.sin(angle)


# ---------------------------------------------------------------------------------------------
# The seeded block poses of render_scene(0): the same ChaCha8 stream and float conversion as
# rand_chacha 0.9 and rand 0.9, so the blocks lie exactly where kt puts them.
# ---------------------------------------------------------------------------------------------


class ChaCha8:
    """rand_chacha's ChaCha8Rng: 8-round ChaCha, 64-bit block counter, stream 0."""

    M32 = 0xFFFFFFFF

    def __init__(self, seed_u64):
        # rand_core's SeedableRng::seed_from_u64: PCG32 output words fill the 32-byte key.
        state, words = seed_u64, []
        for _ in range(8):
            state = (state * 6364136223846793005 + 11634580027462260723) & 0xFFFFFFFFFFFFFFFF
            xorshifted = (((state >> 18) ^ state) >> 27) & self.M32
            rot = state >> 59
            words.append(((xorshifted >> rot) | (xorshifted << (32 - rot))) & self.M32)
        self.key, self.counter, self.buffer = words, 0, []

    @classmethod
    def _quarter(cls, s, a, b, c, d):
        def rotl(x, n):
            return ((x << n) | (x >> (32 - n))) & cls.M32

        s[a] = (s[a] + s[b]) & cls.M32
        s[d] = rotl(s[d] ^ s[a], 16)
        s[c] = (s[c] + s[d]) & cls.M32
        s[b] = rotl(s[b] ^ s[c], 12)
        s[a] = (s[a] + s[b]) & cls.M32
        s[d] = rotl(s[d] ^ s[a], 8)
        s[c] = (s[c] + s[d]) & cls.M32
        s[b] = rotl(s[b] ^ s[c], 7)

    def _block(self):
        constants = [0x61707865, 0x3320646E, 0x79622D32, 0x6B206574]
        start = constants + self.key + [self.counter & self.M32, self.counter >> 32, 0, 0]
        s = list(start)
        for _ in range(4):  # 4 double rounds = 8 rounds
            for a, b, c, d in ((0, 4, 8, 12), (1, 5, 9, 13), (2, 6, 10, 14), (3, 7, 11, 15)):
                self._quarter(s, a, b, c, d)
            for a, b, c, d in ((0, 5, 10, 15), (1, 6, 11, 12), (2, 7, 8, 13), (3, 4, 9, 14)):
                self._quarter(s, a, b, c, d)
        self.counter += 1
        return [(x + y) & self.M32 for x, y in zip(s, start)]

    def next_u64(self):
        # Words are consumed two at a time from whole 16-word blocks, low word first; only
        # u64 draws are made here, so a draw never straddles two blocks.
        if not self.buffer:
            self.buffer = self._block()
        lo, hi = self.buffer.pop(0), self.buffer.pop(0)
        return (hi << 32) | lo

    def random_range(self, low, high):
        """rand 0.9's `random_range(low..high)` for f64: 52 random mantissa bits in [1, 2)."""
        bits = (self.next_u64() >> 12) | (1023 << 52)
        value1_2 = struct.unpack("<d", struct.pack("<Q", bits))[0]
        return (value1_2 - 1.0) * (high - low) + low


def render_scene_blocks(seed=0):
    """(centre, yaw, rgba) of each block of scenarios::render_scene(seed)."""
    rng = ChaCha8(seed)
    blocks = []
    for i, rgba in enumerate(BLOCK_COLOURS):
        x = 0.1 + 0.15 * i + rng.random_range(-0.03, 0.03)
        y = rng.random_range(-0.25, 0.25)
        yaw = rng.random_range(-1.0, 1.0)
        blocks.append(((x, y, TABLE_TOP + BLOCK_HALF), yaw, rgba))
    return blocks


# ---------------------------------------------------------------------------------------------
# The robot from its URDF files: primitive shapes only, the gripper's root fixed to the arm's
# tool0 (Robot::assemble), the arm at its home configuration and the gripper open (value 0).
# ---------------------------------------------------------------------------------------------


@dataclass
class Part:
    """A primitive fixed in the world, or a free box (mass > 0)."""

    kind: str  # "box", "cylinder" or "sphere"
    size: tuple  # box: half extents; cylinder: (radius, half length); sphere: (radius,)
    pose: np.ndarray  # world pose, 4x4
    rgba: tuple
    friction: float
    mass: float = 0.0


def read_urdf(path):
    """Links (name -> list of (kind, size, local 4x4, rgba)) and joints of a primitive-only URDF
    (mimic tags are not read: every joint but the arm's stays at 0 here)."""
    root = ET.parse(path).getroot()
    materials = {m.get("name"): m.find("color") for m in root.findall("material")}

    def origin(element):
        o = element.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        return transform(rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0]), xyz)

    def shape(element):
        g = element.find("geometry")[0]
        if g.tag == "box":
            return "box", tuple(float(v) / 2 for v in g.get("size").split())
        if g.tag == "cylinder":
            return "cylinder", (float(g.get("radius")), float(g.get("length")) / 2)
        if g.tag == "sphere":
            return "sphere", (float(g.get("radius")),)
        raise ValueError(f"{path}: <{g.tag}> is not a primitive this benchmark can build")

    links = {}
    for link in root.findall("link"):
        visuals = []
        for v in link.findall("visual"):
            # A colour given inline, else the named top-level material's (as urdf.rs reads it).
            m, colour = v.find("material"), None
            if m is not None:
                colour = m.find("color") if m.find("color") is not None else materials.get(m.get("name"))
            rgba = tuple(float(c) for c in colour.get("rgba").split()) if colour is not None else DEFAULT_RGBA
            visuals.append((*shape(v), origin(v), rgba))
        collisions = [(*shape(c), origin(c)) for c in link.findall("collision")]
        # One set of shapes serves both contact and drawing in the other engines, which holds
        # when the URDF draws exactly what collides (true of the UR5 and 2F-85 files here).
        same = len(visuals) == len(collisions) and all(
            v[0] == c[0] and np.allclose(v[1], c[1]) and np.allclose(v[2], c[2]) for v, c in zip(visuals, collisions)
        )
        if not same:
            raise ValueError(f"{path}: link {link.get('name')} draws other shapes than it collides with")
        links[link.get("name")] = visuals
    joints = []
    for j in root.findall("joint"):
        axis = j.find("axis")
        joints.append(
            {
                "name": j.get("name"),
                "type": j.get("type"),
                "parent": j.find("parent").get("link"),
                "child": j.find("child").get("link"),
                "origin": origin(j),
                "axis": np.array([float(v) for v in (axis.get("xyz") if axis is not None else "1 0 0").split()]),
            }
        )
    return links, joints


class RobotModel:
    """The UR5 with the 2F-85 on its flange, as one tree rooted at base_link."""

    def __init__(self):
        arm_links, arm_joints = read_urdf(SCENES / "ur5" / "ur5.urdf")
        grip_links, grip_joints = read_urdf(SCENES / "robotiq_2f85" / "robotiq_2f85.urdf")
        mount = {
            "name": "gripper_mount_joint",
            "type": "fixed",
            "parent": "tool0",
            "child": "robotiq_85_base_link",
            "origin": np.eye(4),
            "axis": np.array([0.0, 0.0, 1.0]),
        }
        self.links = {**arm_links, **grip_links}
        self.joints = arm_joints + [mount] + grip_joints
        self.base = transform(None, BASE_POSITION)
        # The arm's six joints in chain order: the movable joints on the path to tool0.
        self.arm_joints = [j["name"] for j in self._path("tool0") if j["type"] != "fixed"]
        self.tcp_link = "tcp"

    def _path(self, link):
        """Joints from the root down to `link`."""
        by_child = {j["child"]: j for j in self.joints}
        path = []
        while link in by_child:
            path.append(by_child[link])
            link = by_child[link]["parent"]
        return path[::-1]

    def link_poses(self, arm_q):
        """World pose of every link. Joints outside the arm (the fingers and their mimic) stay
        at 0: the gripper open, kt's open value (the finger joint's lower limit)."""
        values = dict(zip(self.arm_joints, arm_q))
        poses = {"base_link": self.base}
        pending = list(self.joints)
        while pending:
            ready = [j for j in pending if j["parent"] in poses]
            if not ready:
                raise ValueError(f"joints not below base_link: {[j['name'] for j in pending]}")
            for j in ready:
                q = values.get(j["name"], 0.0)
                if j["type"] in ("revolute", "continuous"):
                    motion = transform(axis_angle(j["axis"], q))
                elif j["type"] == "prismatic":
                    motion = transform(None, j["axis"] * q)
                else:
                    motion = np.eye(4)
                poses[j["child"]] = poses[j["parent"]] @ j["origin"] @ motion
                pending.remove(j)
        return poses

    def home(self):
        """The home configuration: the arm pose putting the tool at HOME_TCP_POSITION pointing
        straight down (robot::top_down(0)), found from NOMINAL_Q as kt's IK picks the solution
        closest to it. kt solves analytically; Gauss-Newton from the nominal pose lands on the
        same branch, to well under a micrometre."""
        target_r = rot_y(math.pi)
        target_p = np.array(HOME_TCP_POSITION)
        q = np.array(NOMINAL_Q)

        def residual(q):
            t = self.link_poses(q)[self.tcp_link]
            return np.concatenate([target_p - t[:3, 3], rotation_error(target_r, t[:3, :3])])

        for _ in range(50):
            e = residual(q)
            if np.linalg.norm(e) < 1e-12:
                break
            h = 1e-7
            jac = np.column_stack([(residual(q + h * d) - residual(q - h * d)) / (2 * h) for d in np.eye(6)])
            q = q - np.linalg.lstsq(jac, e, rcond=None)[0]
        error = np.linalg.norm(residual(q))
        if error > 1e-9:
            raise RuntimeError(f"home IK did not converge (residual {error:.2e})")
        return q

    def parts(self, arm_q):
        poses = self.link_poses(arm_q)
        return [
            Part(kind, size, poses[name] @ local, rgba, ARM_FRICTION)
            for name, shapes in self.links.items()
            for kind, size, local, rgba in shapes
        ]


# ---------------------------------------------------------------------------------------------
# Cameras (camera.rs): OpenCV frames (x right, y down, z along the optical axis).
# ---------------------------------------------------------------------------------------------


@dataclass
class Camera:
    name: str
    pose: np.ndarray  # camera-to-world, OpenCV axes
    fov_deg: float  # vertical = horizontal: the images are square
    near: float
    far: float


def look_pose(position, axis, up):
    """camera::look_pose."""
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    up = np.asarray(up, float)
    y = -(up - z * up.dot(z))
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return transform(np.column_stack([x, y, z]), position)


def rlbench_cameras(tcp_pose):
    """camera::rlbench_cameras; the wrist camera is mounted on the tool, here at its home pose
    (the arm does not move in the benchmark, so that is where kt's wrist camera is too)."""
    cams = [
        Camera("front", look_pose([1.35, 0.0, 1.58], [-0.906, 0.0, -0.423], [-0.423, 0.0, 0.906]), 40.0, 0.01, 4.5),
        Camera(
            "left_shoulder",
            look_pose([-0.175, 0.2, 1.98], [0.416, -0.073, -0.906], [0.893, -0.157, 0.423]),
            40.0,
            0.01,
            3.2,
        ),
        Camera(
            "right_shoulder",
            look_pose([-0.175, -0.2, 1.98], [0.416, 0.073, -0.906], [0.893, 0.157, 0.423]),
            40.0,
            0.01,
            3.2,
        ),
    ]
    wrist_axis = rot_y(math.radians(5.0)) @ np.array([0.0, 0.0, 1.0])
    wrist_mount = look_pose([-0.05, 0.002, -0.092], wrist_axis, [-1.0, 0.0, 0.0])
    cams.append(Camera("wrist", tcp_pose @ wrist_mount, 60.0, 0.01, 3.5))
    return cams


# ---------------------------------------------------------------------------------------------
# The two scenes, engine-neutral: static parts (table, floor, robot) and free boxes.
# ---------------------------------------------------------------------------------------------


def scenery(robot, home):
    return [
        Part("box", TABLE_HALF, transform(None, TABLE_CENTRE), TABLE_RGBA, TABLE_FRICTION),
        Part("box", FLOOR_HALF, transform(None, FLOOR_CENTRE), FLOOR_RGBA, FLOOR_FRICTION),
        *robot.parts(home),
    ]


def physics_scene(robot, home):
    boxes = []
    for i in range(PHYSICS_BOXES):
        x, y = 0.05 + 0.1 * (i % 5), -0.2 + 0.1 * (i // 5)
        pose = transform(None, (x, y, TABLE_TOP + 0.0201))  # world_benchmarks: 0.1 mm above the table
        h = PHYSICS_BOX_HALF
        boxes.append(Part("box", (h, h, h), pose, PHYSICS_BOX_RGBA, OBJECT_FRICTION, PHYSICS_BOX_MASS))
    return scenery(robot, home) + boxes


def render_scene(robot, home):
    blocks = [
        Part("box", (BLOCK_HALF,) * 3, transform(rot_z(yaw), centre), rgba, OBJECT_FRICTION, 0.05)
        for centre, yaw, rgba in render_scene_blocks(0)
    ]
    return scenery(robot, home) + blocks


# ---------------------------------------------------------------------------------------------
# MuJoCo
# ---------------------------------------------------------------------------------------------


def choose_mujoco_gl():
    """Picks an OpenGL backend for MuJoCo before it is imported (it reads MUJOCO_GL once, at
    import): each candidate is tried in a child process, which renders one tiny frame.
    Returns (backend, GL renderer string) or (None, why none works)."""
    candidates = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else ["egl", "osmesa"]
    probe = (
        "import mujoco\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>')\n"
        "r = mujoco.Renderer(m, 8, 8)\n"
        "r.update_scene(mujoco.MjData(m))\n"
        "r.render()\n"
        "from OpenGL import GL\n"
        "print(GL.glGetString(GL.GL_RENDERER).decode())\n"
    )
    failures = []
    for backend in candidates:
        env = dict(os.environ, MUJOCO_GL=backend)
        try:
            out = subprocess.run(
                [sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120
            )
        except subprocess.TimeoutExpired:
            failures.append(f"{backend}: timed out")
            continue
        if out.returncode == 0:
            return backend, out.stdout.strip().splitlines()[-1]
        last = (out.stderr.strip().splitlines() or [f"exit status {out.returncode}"])[-1]
        failures.append(f"{backend}: {last}")
    return None, "; ".join(failures)


def mjcf(parts, cameras=(), size=0):
    """An MJCF model of the scene: static parts are world geoms, free boxes are bodies with a
    free joint. Options are MuJoCo's defaults but for the time step."""
    def f(values):
        return " ".join(repr(float(v)) for v in values)

    def geom(p, pos, quat):
        return (
            f'<geom type="{p.kind}" size="{f(p.size)}" pos="{f(pos)}" quat="{f(quat)}" rgba="{f(p.rgba)}" '
            f'friction="{p.friction!r} 0.005 0.0001"' + (f' mass="{p.mass!r}"' if p.mass > 0 else "") + "/>"
        )

    body = []
    for i, p in enumerate(parts):
        pos, quat = p.pose[:3, 3], quat_wxyz(p.pose[:3, :3])
        if p.mass > 0:
            body.append(f'<body name="box_{i}" pos="{f(pos)}" quat="{f(quat)}"><freejoint/>{geom(p, (0, 0, 0), (1, 0, 0, 0))}</body>')
        else:
            body.append(geom(p, pos, quat))
    for c in cameras:
        # MuJoCo cameras look along their -z with y up in the image: OpenCV's x and -y.
        x, y = c.pose[:3, 0], -c.pose[:3, 1]
        body.append(f'<camera name="{c.name}" pos="{f(c.pose[:3, 3])}" xyaxes="{f(x)} {f(y)}" fovy="{c.fov_deg!r}"/>')
    visual = ""
    if cameras:
        # No multisampling (kt and TinyRenderer draw one sample per pixel). MuJoCo has one pair
        # of clip planes for all cameras, relative to the model's extent: extent 1 makes them
        # metres; depth past each camera's own far plane is clamped to it after readback.
        visual = (
            f'<visual><global offwidth="{size}" offheight="{size}"/><quality offsamples="0"/>'
            f'<map znear="{min(c.near for c in cameras)!r}" zfar="{max(c.far for c in cameras)!r}"/></visual>'
            '<statistic extent="1" center="0 0 1"/>'
        )
    return (
        f'<mujoco model="kt_compare"><option timestep="{DT!r}" gravity="0 0 {GRAVITY!r}"/>{visual}'
        f"<worldbody>{''.join(body)}</worldbody></mujoco>"
    )


def mujoco_physics(robot, home, steps):
    import mujoco

    model = mujoco.MjModel.from_xml_string(mjcf(physics_scene(robot, home)))
    data = mujoco.MjData(model)
    for _ in range(PHYSICS_SETTLE_STEPS):
        mujoco.mj_step(model, data)
    t = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return (time.perf_counter() - t) / steps


def mujoco_settings():
    import mujoco

    o = mujoco.MjModel.from_xml_string(mjcf([])).opt
    return (
        f"{mujoco.mjtIntegrator(o.integrator).name[6:]} integrator, {mujoco.mjtSolver(o.solver).name[6:]} solver, "
        f"{o.iterations} iterations (tolerance {o.tolerance:g}), {mujoco.mjtCone(o.cone).name[7:]} cones, "
        f"sleeping {'on' if o.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP else 'off'}"
    )


def mujoco_render(robot, home, size, frames, one_pass):
    """Median seconds per frame (as kt's row: the mj_step before each frame is not timed): each
    camera drawn and read back into NumPy arrays,
    RGB and depth in metres. `one_pass`: one mjr_render per camera, RGB and depth read from it
    with mjr_readPixels. Otherwise as mujoco.Renderer gives both: an RGB render and a separate
    depth render per camera (its depth mode draws the scene again)."""
    import mujoco

    cameras = rlbench_cameras(robot.link_poses(home)[robot.tcp_link])
    model = mujoco.MjModel.from_xml_string(mjcf(render_scene(robot, home), cameras, size))
    data = mujoco.MjData(model)
    for _ in range(RENDER_SETTLE_STEPS):
        mujoco.mj_step(model, data)
    rgb = [np.empty((size, size, 3), np.uint8) for _ in cameras]
    depth = [np.empty((size, size), np.float32) for _ in cameras]

    if one_pass:
        gl = mujoco.GLContext(size, size)
        gl.make_current()
        context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)
        # MuJoCo draws with reversed Z; read it as mujoco.Renderer does (0 at the far plane).
        context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        scene = mujoco.MjvScene(model, maxgeom=1000)
        option = mujoco.MjvOption()
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        rect = mujoco.MjrRect(0, 0, size, size)
        near = model.vis.map.znear * model.stat.extent
        far = model.vis.map.zfar * model.stat.extent
        raw_rgb = np.empty((size, size, 3), np.uint8)
        raw_depth = np.empty((size, size), np.float32)

        def view(k, c):
            camera.fixedcamid = k
            mujoco.mjv_updateScene(model, data, option, None, camera, mujoco.mjtCatBit.mjCAT_ALL, scene)
            mujoco.mjr_render(rect, scene, context)
            mujoco.mjr_readPixels(raw_rgb, raw_depth, rect, context)
            # OpenGL's rows run bottom-up; reversed-Z depth is 1 at the near plane, 0 at the far.
            rgb[k][:] = raw_rgb[::-1]
            z = raw_depth[::-1].astype(np.float64)
            depth[k][:] = np.minimum(far * near / (near + (far - near) * z), c.far)

        def close():
            context.free()
            gl.free()

    else:
        renderer = mujoco.Renderer(model, size, size)

        def view(k, c):
            renderer.update_scene(data, camera=k)
            renderer.disable_depth_rendering()
            renderer.render(out=rgb[k])
            renderer.enable_depth_rendering()
            renderer.render(out=depth[k])
            np.minimum(depth[k], c.far, out=depth[k])

        close = renderer.close

    def frame():
        for k, c in enumerate(cameras):
            view(k, c)

    frame()  # kt's first frame is not in its per-frame time either
    times = []
    for _ in range(frames):
        mujoco.mj_step(model, data)
        t = time.perf_counter()
        frame()
        times.append(time.perf_counter() - t)
    close()
    return statistics.median(times)


# ---------------------------------------------------------------------------------------------
# PyBullet
# ---------------------------------------------------------------------------------------------


def pybullet_build(parts):
    """A DIRECT-mode PyBullet world with the scene; returns its client id."""
    import pybullet as p

    client = p.connect(p.DIRECT)
    p.setGravity(0, 0, GRAVITY, physicsClientId=client)
    p.setTimeStep(DT, physicsClientId=client)
    for part in parts:
        if part.kind == "box":
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=part.size, physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=part.size, rgbaColor=part.rgba, physicsClientId=client)
        elif part.kind == "cylinder":
            radius, length = part.size[0], 2 * part.size[1]
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=length, physicsClientId=client)
            vis = p.createVisualShape(
                p.GEOM_CYLINDER, radius=radius, length=length, rgbaColor=part.rgba, physicsClientId=client
            )
        else:
            col = p.createCollisionShape(p.GEOM_SPHERE, radius=part.size[0], physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_SPHERE, radius=part.size[0], rgbaColor=part.rgba, physicsClientId=client)
        body = p.createMultiBody(
            baseMass=part.mass,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=part.pose[:3, 3],
            baseOrientation=xyzw(quat_wxyz(part.pose[:3, :3])),
            physicsClientId=client,
        )
        # Bullet multiplies the two bodies' friction coefficients; the square root on every
        # body gives each box-table and box-box pair the coefficient kt gives it.
        p.changeDynamics(body, -1, lateralFriction=math.sqrt(part.friction), physicsClientId=client)
        if part.mass > 0:
            # kt's objects never sleep; Bullet's would once at rest.
            p.changeDynamics(
                body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=client
            )
    return client


def pybullet_physics(robot, home, steps):
    import pybullet as p

    client = pybullet_build(physics_scene(robot, home))
    for _ in range(PHYSICS_SETTLE_STEPS):
        p.stepSimulation(physicsClientId=client)
    t = time.perf_counter()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=client)
    per = (time.perf_counter() - t) / steps
    p.disconnect(client)
    return per


def pybullet_settings():
    import pybullet as p

    client = p.connect(p.DIRECT)
    p.setTimeStep(DT, physicsClientId=client)
    e = p.getPhysicsEngineParameters(physicsClientId=client)
    p.disconnect(client)
    return (
        f"{e['numSolverIterations']} solver iterations, {e['numSubSteps']} substeps, "
        "multibody (reduced-coordinate) bodies, sleeping off for the boxes"
    )


def pybullet_render(robot, home, size, frames):
    """Median seconds per frame (the stepSimulation before each frame is not timed):
    getCameraImage with the CPU TinyRenderer for
    each camera (no segmentation mask: kt makes none), depth converted to metres."""
    import pybullet as p

    cameras = rlbench_cameras(robot.link_poses(home)[robot.tcp_link])
    client = pybullet_build(render_scene(robot, home))
    for _ in range(RENDER_SETTLE_STEPS):
        p.stepSimulation(physicsClientId=client)
    views = []
    for c in cameras:
        eye, axis, up = c.pose[:3, 3], c.pose[:3, 2], -c.pose[:3, 1]
        view = p.computeViewMatrix(eye, eye + axis, up, physicsClientId=client)
        proj = p.computeProjectionMatrixFOV(c.fov_deg, 1.0, c.near, c.far, physicsClientId=client)
        views.append((view, proj, c.near, c.far))

    def frame():
        images = []
        for view, proj, near, far in views:
            _, _, rgba, zbuf, _ = p.getCameraImage(
                size,
                size,
                view,
                proj,
                shadow=0,
                flags=p.ER_NO_SEGMENTATION_MASK,
                renderer=p.ER_TINY_RENDERER,
                physicsClientId=client,
            )
            rgb = np.ascontiguousarray(np.reshape(rgba, (size, size, 4))[:, :, :3])
            zbuf = np.reshape(zbuf, (size, size))
            images.append((rgb, (far * near / (far - (far - near) * zbuf)).astype(np.float32)))
        return images

    frame()
    times = []
    for _ in range(frames):
        p.stepSimulation(physicsClientId=client)
        t = time.perf_counter()
        frame()
        times.append(time.perf_counter() - t)
    p.disconnect(client)
    return statistics.median(times)


# ---------------------------------------------------------------------------------------------
# kt
# ---------------------------------------------------------------------------------------------


def parse_kt_table(text):
    """Rows of `format_table` (bench.rs) as {name: (value, detail)}. The dashes under the header
    give the column widths: name padded to w0, value right-aligned in w1, two spaces apart."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("benchmark") and i + 1 < len(lines):
            dashes = lines[i + 1].split("  ")
            w0, w1 = len(dashes[0]), len(dashes[1])
            return {
                row[:w0].rstrip(): (row[w0 + 2 : w0 + 2 + w1].strip(), row[w0 + 4 + w1 :])
                for row in lines[i + 2 :]
                if row.strip()
            }
    raise ValueError("no benchmark table in kt's output:\n" + text)


def seconds(value):
    """kt's "12.3 us" / "4.56 ms" (a trailing word such as "median" is ignored) in seconds."""
    number, unit = value.split()[:2]
    return float(number) * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]


def run_kt(kt, args):
    out = subprocess.run([str(kt), *args], capture_output=True, text=True, cwd=REPO)
    if out.returncode != 0:
        raise RuntimeError(f"kt {' '.join(args)} failed ({out.returncode}):\n{out.stderr}")
    return parse_kt_table(out.stdout)


def kt_physics(kt):
    # --plans 1: the planning rows are not compared, and fewer plans keep each repeat short.
    value, detail = run_kt(kt, ["bench", "world", "--plans", "1"])[KT_PHYSICS_ROW]
    return seconds(value), detail


def kt_render(kt, size, frames):
    rows = run_kt(kt, ["bench", "render", "--size", str(size), "--frames", str(frames)])
    value, _ = rows[KT_RENDER_ROW.format(size=size)]
    return seconds(value), rows["renderer start, first frame"][1]


def kt_version(kt):
    out = subprocess.run([str(kt), "--version"], capture_output=True, text=True)
    # kt prints "kt 0.1.0, commit HASH[-dirty]": the commit the binary was built from, which
    # need not be the checkout's. The name is the row's label already.
    return out.stdout.strip().removeprefix("kt ") if out.returncode == 0 else "(no --version)"


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------


def machine():
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{model}, {os.cpu_count()} logical cores ({usable} usable), {platform.system()} {platform.machine()}"


def fmt_time(s):
    return f"{s * 1e6:.1f} us" if s < 1e-3 else f"{s * 1e3:.2f} ms"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kt", type=Path, default=REPO / "target" / "release" / "kt",
                        help="the kt binary (default: target/release/kt in this repository)")
    parser.add_argument("--steps", type=int, default=KT_PHYSICS_STEPS,
                        help="timed physics steps for MuJoCo and PyBullet (kt always times 2400)")
    parser.add_argument("--frames", type=int, default=100, help="timed frames per rendering run, all engines")
    parser.add_argument("--size", type=int, default=128, help="image width and height")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each benchmark; the median is reported")
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args()
    if not args.kt.is_file():
        sys.exit(f"no kt binary at {args.kt}: run `cargo build --release` or pass --kt")

    missing = [name for name in ("mujoco", "pybullet") if importlib.util.find_spec(name) is None]
    if missing:
        sys.exit(f"missing {', '.join(missing)}: python3 -m pip install -r benches/requirements.txt")
    gl_backend, gl_info = choose_mujoco_gl()
    # With no working backend, MuJoCo is still imported for physics, with its OpenGL off.
    os.environ["MUJOCO_GL"] = gl_backend or "disable"
    import mujoco
    import pybullet

    # Read before the runs: the working tree's state then is what the kt binary was built from.
    versions = {
        "mujoco": mujoco.__version__,
        "pybullet": importlib.metadata.version("pybullet"),
        "numpy": np.__version__,
        "kt": kt_version(args.kt),
        "python": platform.python_version(),
    }
    robot = RobotModel()
    home = robot.home()

    # Engine -> seconds per step (per frame) of each repeat. A MuJoCo rendering entry stays
    # empty when no OpenGL backend works; the report then says why.
    physics = {"kt": [], "MuJoCo": [], "PyBullet": []}
    render = {"kt": [], "MuJoCo, one pass": [], "MuJoCo, Renderer": [], "PyBullet": []}
    kt_detail = kt_adapter = ""
    for r in range(args.repeats):
        print(f"repeat {r + 1}/{args.repeats}: physics", file=sys.stderr, flush=True)
        t, kt_detail = kt_physics(args.kt)
        physics["kt"].append(t)
        physics["MuJoCo"].append(mujoco_physics(robot, home, args.steps))
        physics["PyBullet"].append(pybullet_physics(robot, home, args.steps))
        print(f"repeat {r + 1}/{args.repeats}: rendering", file=sys.stderr, flush=True)
        t, kt_adapter = kt_render(args.kt, args.size, args.frames)
        render["kt"].append(t)
        if gl_backend:
            render["MuJoCo, one pass"].append(mujoco_render(robot, home, args.size, args.frames, True))
            render["MuJoCo, Renderer"].append(mujoco_render(robot, home, args.size, args.frames, False))
        render["PyBullet"].append(pybullet_render(robot, home, args.size, args.frames))

    def mujoco_gl(how):
        return f"MUJOCO_GL={gl_backend} ({gl_info}); {how}" if gl_backend else f"no OpenGL backend works: {gl_info}"

    setups = {
        ("physics", "kt"): f"rapier; {kt_detail}",
        ("physics", "MuJoCo"): mujoco_settings(),
        ("physics", "PyBullet"): pybullet_settings(),
        ("render", "kt"): f"wgpu on {kt_adapter}; the 4 views in one submission, RGB and depth from one draw",
        ("render", "MuJoCo, one pass"): mujoco_gl("per view one mjr_render, RGB and depth read from it"),
        ("render", "MuJoCo, Renderer"): mujoco_gl("per view mujoco.Renderer's RGB render, then its depth render"),
        ("render", "PyBullet"): "getCameraImage, ER_TINY_RENDERER (CPU, one thread), DIRECT mode, no shadows",
    }
    titles = {
        "physics": f"{KT_PHYSICS_ROW} (time per step)",
        "render": KT_RENDER_ROW.format(size=args.size) + " (median time per frame; the physics step between frames is not timed)",
    }
    results = []
    for bench, samples in (("physics", physics), ("render", render)):
        ref = statistics.median(samples["kt"])
        for engine, s in samples.items():
            med = statistics.median(s) if s else None
            results.append(
                {
                    "benchmark": titles[bench],
                    "engine": engine,
                    "seconds": s,
                    "median_s": med,
                    "ratio_to_kt": med / ref if med is not None else None,
                    "setup": setups[(bench, engine)],
                }
            )

    differences = [
        "Robot: kt's links are kinematic bodies set to the home pose every step; MuJoCo and PyBullet get "
        "the same primitives (read from the two URDFs, the gripper fixed on tool0, the home configuration "
        "found by IK) as static geometry. Nothing touches the robot in either scene.",
        "Friction: rapier averages the two coefficients, MuJoCo takes the larger, Bullet multiplies them; "
        "every box-table and box-box pair has 0.8 in each engine.",
        "Solvers are each engine's defaults (kt: rapier 0.36's, 4 solver iterations; contact "
        "recycling off); dt 1/240 s in all three; no body sleeps.",
        f"Physics steps timed: kt {KT_PHYSICS_STEPS}, MuJoCo and PyBullet {args.steps}, each after "
        f"{PHYSICS_SETTLE_STEPS} settling steps; every repeat builds its scene anew.",
        "Rendering: kt draws the four views into one target and reads them back once; MuJoCo and PyBullet "
        "draw and read back one view at a time. Shading, tessellation and lighting are each renderer's own "
        "(MuJoCo: its headlight, no shadows, no multisampling).",
        "MuJoCo has one pair of clip planes (0.01 m, 4.5 m) for all cameras; its depth is clamped to "
        "each camera's far plane (front 4.5 m, shoulders 3.2 m, wrist 3.5 m) after readback.",
        "MuJoCo and PyBullet are driven from Python: every timed step and view includes a call from "
        "the interpreter into the engine.",
    ]

    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"machine:  {machine()}")
    print(f"date:     {now}")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()))
    print(f"options:  --steps {args.steps} --frames {args.frames} --size {args.size} --repeats {args.repeats}")
    print(f"median of {args.repeats} repeats, [min, max]; ratio = other engine / kt (above 1: kt is faster)")
    width = max(len(e) for e in render)
    for bench in ("physics", "render"):
        print(f"\n{titles[bench]}")
        for row in (r for r in results if r["benchmark"] == titles[bench]):
            if row["median_s"] is None:
                print(f"  {row['engine']:<{width}}  unavailable")
                continue
            spread = f"[{fmt_time(min(row['seconds']))}, {fmt_time(max(row['seconds']))}]"
            print(f"  {row['engine']:<{width}}  {fmt_time(row['median_s']):>9}  {spread:<21}  {row['ratio_to_kt']:5.2f}")
    print("\nsetups:")
    for (bench, engine), setup in setups.items():
        print(f"  {bench:<7} {engine:<{width}}  {setup}")
    print("\nscene and setting differences:")
    for d in differences:
        print(f"  - {d}")

    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "machine": machine(),
                    "date": now,
                    "versions": versions,
                    "options": {"steps": args.steps, "frames": args.frames, "size": args.size, "repeats": args.repeats},
                    "results": results,
                    "differences": differences,
                },
                indent=2,
            )
            + "\n"
        )


if __name__ == "__main__":
    main()
