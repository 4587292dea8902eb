#!/usr/bin/env python3
"""Robustness of `kt` against malformed input: what happens on a few hundred bad files and values.

Generates deterministic malformed inputs in four classes and runs a given `kt` binary on each,
one process at a time, every one with a timeout and an address-space limit (RLIMIT_AS, 4 GiB):

  urdf    `kt robot --urdf FILE [--fk 0]`: a 3-link arm written here and the URDF files under
          scenes/, with NaN / inf / 1e309 / empty / "abc" in every numeric attribute, broken
          structure (missing, duplicate and dangling names, cycles, two roots, 20,000 nested
          elements, 5,000- and 20,000-joint chains, /dev/zero, truncation, non-UTF-8 bytes,
          entity expansion) and bad meshes (STL claiming 10^9 triangles, NaN vertex, empty STL,
          ASCII garbage, OBJ index out of range, missing file).
  mcap    `kt train --demos DIR --steps 1` on one demo file recorded by `kt demos` and corrupted:
          truncated, single bit flips (the region each lands in is recorded), zeroed blocks,
          appended garbage, empty; and a demo of another task.
  config  `kt train --config FILE.json --steps 2` on the cpu-small preset with bad values.
  cli     bad command-line values for eval / demos / train / robot / results merge, shard
          folders merged wrongly, an episodes.jsonl that is a symlink to /dev/zero, broken
          checkpoints.

Each case says whether its input is valid or invalid, and gets one outcome:
  refused_cleanly   non-zero exit, no panic, and the first message line names the file,
                    element, key or option (one of the case's `names`) without Rust debug text
  refused_unclear   non-zero exit, but the message is empty, debug text, or names none of them
  panic             exit code 101 or "panicked" on stderr
  abort             killed by a signal, exit 134/137, allocation failure or stack overflow
  hang              ran past its timeout (or past its hang threshold, e.g. 10 s for the chain)
  accepted_wrongly  exit 0 on invalid input
  accepted_ok       exit 0 on valid (control) input
  rejected_valid    non-zero exit on valid (control) input

Usage: python3 scripts/robustness.py --kt PATH --work DIR --out FILE.json [--md FILE.md]
"""

import argparse, dataclasses, hashlib, json, os, re, resource, shutil, signal, struct, subprocess, sys, time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MEM_LIMIT = 4 << 30
OUTCOMES = ["refused_cleanly", "refused_unclear", "panic", "abort", "hang",
            "accepted_wrongly", "accepted_ok", "rejected_valid"]
BAD_NUMBERS = {"nan": "NaN", "inf": "inf", "neginf": "-inf", "1e309": "1e309", "empty": "", "abc": "abc"}


@dataclasses.dataclass
class Case:
    cls: str
    name: str
    expected: str            # "valid" or "invalid"
    args: list               # arguments after the kt binary
    names: list              # any of these in the message makes a refusal clean
    timeout: float = 20.0
    hang_after: float = None  # seconds after which even a finished run counts as a hang
    note: str = ""


def noise(n, seed):
    """Deterministic pseudo-random bytes."""
    out, h = bytearray(), hashlib.sha256(seed.encode()).digest()
    while len(out) < n:
        h = hashlib.sha256(h).digest()
        out += h
    return bytes(out[:n])


def write(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def local(text, work):
    """Text with this machine's paths taken out: the work folder as WORK, the repository as
    paths relative to its root."""
    return text.replace(str(work), "WORK").replace(str(REPO) + "/", "")


# ---------------------------------------------------------------- running and classifying

def limits():
    os.nice(5)
    resource.setrlimit(resource.RLIMIT_AS, (MEM_LIMIT, MEM_LIMIT))
    resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 30, 1 << 30))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def run(kt, args, work, timeout, env):
    """Runs kt with args; returns (exit code or -signal, timed_out, seconds, stdout, stderr)."""
    logs = work / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    with open(logs / "stdout", "wb+") as out, open(logs / "stderr", "wb+") as err:
        start = time.monotonic()
        p = subprocess.Popen([str(kt)] + [str(a) for a in args], stdin=subprocess.DEVNULL, stdout=out,
                             stderr=err, cwd=work, env=env, preexec_fn=limits, start_new_session=True)
        timed_out = False
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(p.pid, signal.SIGKILL)
            rc = p.wait()
        secs = time.monotonic() - start
        texts = []
        for f in (out, err):  # the first and last 32 KiB only: some failures print without end
            size, _ = f.seek(0, 2), f.seek(0)
            head = f.read(32768)
            f.seek(max(32768, size - 32768))
            texts.append((head + f.read()).decode("utf-8", "replace"))
    return rc, timed_out, secs, texts[0], texts[1]


# Rust Debug output: Some(..), Ok(..), Enum::Variant, CamelCase(..), Struct { field: .. }
DEBUG_TEXT = re.compile(r"\bSome\(|\bOk\(|\bErr\(|\w::[A-Z]|\b[A-Z][a-z]+[A-Z]\w*[({]|\b[A-Z]\w* \{ \w+[:,]|\{ \w+: ")


def classify(case, rc, timed_out, secs, out, err):
    """Returns (outcome, message line, note)."""
    err = re.sub(r"thread '([^']*)' \(\d+\)", r"thread '\1'", err)  # thread ids differ between runs
    lines = [l.strip() for l in err.splitlines() if l.strip()]
    msg = lines[0] if lines else ""
    notes = []
    if not msg and rc != 0:  # only a message on stderr counts; stdout's last line goes to the note
        tail = [l.strip() for l in out.splitlines() if l.strip()]
        notes.append("nothing on stderr" + (f"; stdout ends: {tail[-1][:120]}" if tail else ""))
    if re.search(r"\b(nan|NaN|-?inf)\b", out):
        notes.append("NaN or inf in stdout")
    if timed_out:
        return "hang", msg, f"killed after {case.timeout:.0f} s"
    if case.hang_after and secs > case.hang_after:
        return "hang", msg, f"finished (exit {rc}) after {secs:.1f} s, over {case.hang_after:.0f} s"
    if rc < 0 or rc in (134, 137) or "memory allocation of" in err or "overflowed its stack" in err:
        sig = signal.Signals(-rc).name if rc < 0 and -rc in signal.valid_signals() else str(rc)
        return "abort", msg, ", ".join([f"exit/signal {sig}"] + notes)
    if rc == 101 or "panicked" in err:
        panic = next((l for l in lines if "panicked" in l), msg)
        i = lines.index(panic) if panic in lines else -1
        where = lines[i + 1] if 0 <= i < len(lines) - 1 else ""
        return "panic", panic, ", ".join(notes + ([where] if where else []))
    if rc == 0:
        return ("accepted_ok" if case.expected == "valid" else "accepted_wrongly"), msg, ", ".join(notes)
    if case.expected == "valid":
        return "rejected_valid", msg, ", ".join(notes)
    named = any(n.lower() in msg.lower() for n in case.names)
    if msg and named and not DEBUG_TEXT.search(msg):
        return "refused_cleanly", msg, ", ".join(notes)
    why = "no stderr message" if not msg else ("debug text" if DEBUG_TEXT.search(msg) else "names none of " + repr(case.names))
    return "refused_unclear", msg, ", ".join(notes + [why])


# ---------------------------------------------------------------- URDF cases

ARM = """<?xml version="1.0"?>
<robot name="arm3">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="base_link">
    <visual><origin xyz="{v_xyz}" rpy="{v_rpy}"/><geometry><box size="{box}"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="{v_xyz}"/><geometry><box size="{box}"/></geometry></collision>
    <inertial><origin xyz="{i_xyz}"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>
  </link>
  <link name="link1">
    <visual><geometry><cylinder radius="{cyl_r}" length="{cyl_l}"/></geometry>
      <material name="red"><color rgba="{rgba}"/></material></visual>
    <collision><geometry><cylinder radius="{cyl_r}" length="{cyl_l}"/></geometry></collision>
  </link>
  <link name="link2">
    <visual><geometry><sphere radius="{sphere_r}"/></geometry></visual>
    <collision><geometry><mesh filename="{mesh}" scale="{mesh_scale}"/></geometry></collision>
  </link>
  <link name="link3"/>
  <link name="tool0"/>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="{j_xyz}" rpy="{j_rpy}"/><axis xyz="{axis}"/>
    <limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>
    <dynamics damping="{damping}" friction="{friction}"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 0.3"/><axis xyz="{p_axis}"/>
    <limit lower="{p_lower}" upper="{p_upper}" effort="50" velocity="0.5"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="link2"/><child link="link3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
    <mimic joint="j1" multiplier="{mimic_mult}" offset="{mimic_off}"/>
  </joint>
  <joint name="tool_joint" type="fixed"><parent link="link3"/><child link="tool0"/><origin xyz="0 0 0.1"/></joint>
</robot>
"""
ARM_DEFAULTS = dict(
    v_xyz="0 0 0.05", v_rpy="0 0 0", box="0.2 0.2 0.1", i_xyz="0 0 0.05", mass="2.0", ixx="0.01", ixy="0",
    ixz="0", iyy="0.01", iyz="0", izz="0.01", cyl_r="0.04", cyl_l="0.3", rgba="1 0 0 1", sphere_r="0.05",
    mesh="tetra.stl", mesh_scale="1 1 1", j_xyz="0 0 0.1", j_rpy="0 0 0", axis="0 0 1", lower="-3.14",
    upper="3.14", effort="100", velocity="2", damping="0.5", friction="0.1", p_axis="1 0 0", p_lower="0",
    p_upper="0.2", mimic_mult="0.5", mimic_off="0.1")
# An infinite limit can be read as "no limit": lower = -inf, upper / velocity / effort = +inf.
DEBATABLE = {("lower", "neginf"), ("p_lower", "neginf")} | {
    (s, t) for s in ("upper", "p_upper", "velocity", "effort") for t in ("inf", "1e309")}


def stl_binary(tris, count=None):
    data = b"robustness".ljust(80, b" ") + struct.pack("<I", len(tris) if count is None else count)
    for t in tris:
        data += struct.pack("<3f", 0, 0, 1) + b"".join(struct.pack("<3f", *v) for v in t) + b"\0\0"
    return data


TETRA_V = [(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)]
TETRA = [(TETRA_V[a], TETRA_V[b], TETRA_V[c]) for a, b, c in [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]]
OBJ = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def urdf_cases(work, scenes):
    d = work / "urdf"
    write(d / "tetra.stl", stl_binary(TETRA))
    cases = []

    def add(name, text, expected="invalid", fk=False, names=None, note="", **kw):
        path = write(d / f"{name}.urdf", text)
        args = ["robot", "--urdf", path] + (["--fk", "0"] if fk else [])
        cases.append(Case("urdf", name, expected, args, names or [f"{name}.urdf"], note=note, **kw))

    def arm(**over):
        return ARM.format(**{**ARM_DEFAULTS, **over})

    add("arm_control", arm(), "valid", fk=True)
    for slot, default in ARM_DEFAULTS.items():
        if slot == "mesh":
            continue
        for tag, bad in BAD_NUMBERS.items():
            parts = default.split()
            value = " ".join([bad] + parts[1:]) if len(parts) > 1 and bad else bad
            note = "an infinite limit can be read as 'no limit'" if (slot, tag) in DEBATABLE else ""
            add(f"arm_{slot}_{tag}", arm(**{slot: value}), fk=True, note=note)
    semantic = {
        "mass_negative": dict(mass="-1"), "velocity_negative": dict(velocity="-2"),
        "effort_negative": dict(effort="-100"), "mesh_scale_zero": dict(mesh_scale="0 0 0"),
        "mesh_scale_one_zero": dict(mesh_scale="0 1 1"), "lower_above_upper": dict(lower="1", upper="-1"),
        "axis_zero": dict(axis="0 0 0"), "prismatic_axis_zero": dict(p_axis="0 0 0"),
        "box_negative": dict(box="-0.2 0.2 0.1"), "box_zero": dict(box="0 0.2 0.1"),
        "box_two_values": dict(box="0.2 0.2"), "box_four_values": dict(box="0.2 0.2 0.1 0.1"),
        "cylinder_radius_zero": dict(cyl_r="0"), "cylinder_length_negative": dict(cyl_l="-0.3"),
        "sphere_radius_negative": dict(sphere_r="-0.05"), "inertia_negative": dict(ixx="-0.01"),
        "rgba_three_values": dict(rgba="1 0 0"), "rgba_out_of_range": dict(rgba="2 0 -1 1"),
        "origin_two_values": dict(j_xyz="0 0"), "origin_hex": dict(j_xyz="0x10 0 0"),
        "mimic_multiplier_huge": dict(mimic_mult="1e308"),
    }
    for name, over in semantic.items():
        add(f"arm_{name}", arm(**over), fk=True)

    # Meshes, in link2's collision.
    meshes = {
        "stl_ascii_control": ("valid", "m.stl", "solid t\n" + "".join(
            "facet normal 0 0 1\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in t)
            + "endloop\nendfacet\n" for t in TETRA) + "endsolid t\n"),
        "obj_control": ("valid", "m.obj", OBJ),
        "stl_claims_1e9_triangles": ("invalid", "m.stl", stl_binary(TETRA, count=10 ** 9)),
        "stl_nan_vertex": ("invalid", "m.stl", stl_binary([((float("nan"), 0, 0),) + TETRA[0][1:]] + TETRA[1:])),
        "stl_zero_triangles": ("invalid", "m.stl", stl_binary([])),
        "stl_empty_file": ("invalid", "m.stl", b""),
        "stl_ascii_garbage": ("invalid", "m.stl", "solid t\nfacet normal a b c\nouter loop\nvertex 1 2\n%%%\n"),
        "stl_truncated": ("invalid", "m.stl", stl_binary(TETRA)[:150]),
        "obj_index_out_of_range": ("invalid", "m.obj", OBJ + "f 1 2 99\n"),
        "obj_index_zero": ("invalid", "m.obj", OBJ + "f 0 1 2\n"),
        "obj_negative_index_out_of_range": ("invalid", "m.obj", OBJ + "f -1 -2 -50\n"),
        "obj_nan_vertex": ("invalid", "m.obj", OBJ.replace("v 0 0 0\n", "v nan 0 0\n")),
        "obj_garbage": ("invalid", "m.obj", noise(2000, "obj")),
        "dae_garbage": ("invalid", "m.dae", "<COLLADA><library_geometries><geometry><mesh><source>"),
        "ply_unsupported": ("invalid", "m.ply", "ply\nformat ascii 1.0\nend_header\n"),
    }
    for name, (expected, fname, data) in meshes.items():
        mesh = write(d / "meshes" / name / fname, data)
        add(f"mesh_{name}", arm(mesh=str(mesh.relative_to(d))), expected, fk=True,
            names=[f"mesh_{name}.urdf", fname])
    (d / "meshes" / "zero.stl").unlink(missing_ok=True)
    os.symlink("/dev/zero", d / "meshes" / "zero.stl")
    add("mesh_symlink_dev_zero", arm(mesh="meshes/zero.stl"), names=["zero.stl", "mesh_symlink_dev_zero"])
    add("mesh_missing_file", arm(mesh="meshes/nope.stl"), names=["nope.stl"])
    add("mesh_missing_package", arm(mesh="package://nopkg/m.stl"), names=["nopkg"])
    add("mesh_is_directory", arm(mesh="meshes"), names=["meshes", "mesh_is_directory"])

    def mini(body, name=' name="r"'):
        return f'<?xml version="1.0"?>\n<robot{name}>\n{body}\n</robot>\n'

    def joint(name, parent, child, kind="revolute", extra='<limit lower="-1" upper="1" effort="1" velocity="1"/>'):
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                f'<axis xyz="0 0 1"/>{extra}</joint>')

    links = lambda *ns: "".join(f'<link name="{n}"/>' for n in ns)
    structural = {
        "one_link_only": ("valid", mini(links("a"))),
        "continuous_without_limit": ("valid", mini(links("a", "b") + joint("j", "a", "b", "continuous", ""))),
        "empty_robot": ("invalid", '<?xml version="1.0"?>\n<robot name="r"/>\n'),
        "empty_robot_no_name": ("invalid", "<robot/>"),
        "robot_without_name": ("invalid", mini(links("a"), name="")),
        "link_without_name": ("invalid", mini('<link/>' + links("a"))),
        "joint_without_name": ("invalid", mini(links("a", "b") + joint("j", "a", "b").replace(' name="j"', ""))),
        "duplicate_link": ("invalid", mini(links("a", "b", "b") + joint("j", "a", "b"))),
        "duplicate_joint": ("invalid", mini(links("a", "b", "c") + joint("j", "a", "b") + joint("j", "b", "c"))),
        "dangling_parent": ("invalid", mini(links("a", "b") + joint("j", "nope", "b"))),
        "dangling_child": ("invalid", mini(links("a", "b") + joint("j", "a", "nope"))),
        "cycle_no_root": ("invalid", mini(links("a", "b") + joint("j1", "a", "b") + joint("j2", "b", "a"))),
        "cycle_below_root": ("invalid", mini(links("r0", "a", "b") + joint("j0", "r0", "a") + joint("j1", "a", "b")
                                              + joint("j2", "b", "a"))),
        "self_loop": ("invalid", mini(links("a") + joint("j", "a", "a"))),
        "two_roots": ("invalid", mini(links("a", "b", "c") + joint("j", "a", "b"))),
        "child_of_two_joints": ("invalid", mini(links("a", "b", "c") + joint("j1", "a", "c") + joint("j2", "b", "c"))),
        "joint_without_type": ("invalid", mini(links("a", "b") + joint("j", "a", "b").replace(' type="revolute"', ""))),
        "joint_type_unknown": ("invalid", mini(links("a", "b") + joint("j", "a", "b", "ball"))),
        "joint_type_floating": ("invalid", mini(links("a", "b") + joint("j", "a", "b", "floating", ""))),
        "joint_type_planar": ("invalid", mini(links("a", "b") + joint("j", "a", "b", "planar"))),
        "revolute_without_limit": ("invalid", mini(links("a", "b") + joint("j", "a", "b", extra=""))),
        "joint_without_parent": ("invalid", mini(links("a", "b") + joint("j", "a", "b").replace('<parent link="a"/>', ""))),
        "mimic_undefined": ("invalid", mini(links("a", "b") + joint("j", "a", "b", extra='<limit lower="-1" upper="1" '
                                             'effort="1" velocity="1"/><mimic joint="nope"/>'))),
        "mimic_itself": ("invalid", mini(links("a", "b") + joint("j", "a", "b", extra='<limit lower="-1" upper="1" '
                                          'effort="1" velocity="1"/><mimic joint="j"/>'))),
        "empty_geometry": ("invalid", mini('<link name="a"><visual><geometry/></visual></link>')),
        "two_shapes_in_geometry": ("invalid", mini('<link name="a"><visual><geometry><box size="1 1 1"/>'
                                                    '<sphere radius="1"/></geometry></visual></link>')),
        "unknown_shape": ("invalid", mini('<link name="a"><visual><geometry><cone radius="1"/></geometry></visual></link>')),
        "visual_without_geometry": ("invalid", mini('<link name="a"><visual><origin xyz="0 0 0"/></visual></link>')),
        "root_not_robot": ("invalid", '<model name="r"><link name="a"/></model>'),
        "two_root_elements": ("invalid", mini(links("a")) + mini(links("b"))),
        "not_xml": ("invalid", "this is not a URDF file\n"),
        "empty_file": ("invalid", ""),
        "whitespace_only": ("invalid", "   \n\n\t"),
        "utf8_bom": ("valid", "\ufeff" + mini(links("a"))),
        "nul_byte": ("invalid", mini(links("a")).replace("<link", "<li\0nk")),
        "non_utf8_in_comment": ("invalid", mini(links("a")).encode().replace(b"<link", b"<!-- \xff\xfe --><link")),
        "non_utf8_in_name": ("invalid", mini(links("a")).encode().replace(b'name="a"', b'name="\xe9\xff"')),
        "utf16_be_with_bom": ("invalid", b"\xfe\xff" + mini(links("a")).encode("utf-16-be")),
        "nested_1000_in_link": ("valid", mini('<link name="a">' + "<a>" * 1000 + "</a>" * 1000 + "</link>")),
        "nested_20000_in_link": ("invalid", mini('<link name="a">' + "<a>" * 20000 + "</a>" * 20000 + "</link>")),
        "entity_expansion": ("invalid", '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">'
                             + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8))
                             + ']>\n<robot name="&i;"><link name="a"/></robot>\n'),
    }
    for name, (expected, text) in structural.items():
        add(name, text, expected, note={
            "utf8_bom": "valid XML if the BOM is ignored", "utf16_be_with_bom": "well-formed XML, but not UTF-8",
            "nested_1000_in_link": "unknown elements are ignored in URDF",
            "nested_20000_in_link": "a clean refusal (depth limit) is the expected outcome; acceptance would be"
                                    " defensible too"}.get(name, ""))
    for n, hang in ((5000, None), (20000, 10.0)):
        body = links(*[f"l{i}" for i in range(n + 1)]) + "".join(
            joint(f"j{i}", f"l{i}", f"l{i + 1}") for i in range(n))
        add(f"chain_{n}_joints", mini(body), "valid", fk=True, timeout=20, hang_after=hang,
            note="a long but valid chain; hang if over 10 s" if hang else "a long but valid chain")
    cases.append(Case("urdf", "dev_zero", "invalid", ["robot", "--urdf", "/dev/zero"], ["/dev/zero"]))
    cases.append(Case("urdf", "nonexistent_file", "invalid", ["robot", "--urdf", d / "nope.urdf"], ["nope.urdf"]))
    cases.append(Case("urdf", "directory", "invalid", ["robot", "--urdf", d / "meshes"], ["meshes"]))

    # The project's own URDF files: as they are, truncated, and with a few mutations.
    for src in sorted(scenes.rglob("*.urdf")):
        text, stem = src.read_text(), src.stem
        add(f"scene_{stem}_control", text, "valid")
        for frac in (0.25, 0.5, 0.75):
            add(f"scene_{stem}_truncated_{int(frac * 100)}", text[: int(len(text) * frac)])
        add(f"scene_{stem}_truncated_last_byte", text.rstrip()[:-1])
        add(f"scene_{stem}_first_xyz_nan", re.sub(r'xyz="[^"\s]*', 'xyz="NaN', text, count=1))
        add(f"scene_{stem}_first_mass_abc", re.sub(r'<mass value="[^"]*"', '<mass value="abc"', text, count=1))
        first_link = re.search(r"<link [^>]*?(/>|>.*?</link>)", text, re.S)
        if first_link:
            add(f"scene_{stem}_duplicate_link", text.replace(first_link.group(0), first_link.group(0) * 2, 1))
    return cases


# ---------------------------------------------------------------- MCAP cases

OPS = {1: "header", 2: "footer", 3: "schema", 4: "channel", 5: "message", 6: "chunk", 7: "message index",
       8: "chunk index", 9: "attachment", 10: "attachment index", 11: "statistics", 12: "metadata",
       13: "metadata index", 14: "summary offset", 15: "data end"}


def mcap_regions(b):
    """(start, end, name) for every record of an MCAP file, chunks split into header and data."""
    regions, pos, summary = [(0, 8, "leading magic")], 8, False
    while pos + 9 <= len(b) - 8:
        op, length = b[pos], struct.unpack_from("<Q", b, pos + 1)[0]
        end = pos + 9 + length
        name = ("summary " if summary and op != 2 else "") + OPS.get(op, f"opcode {op:#x}")
        if op == 6:
            comp_len = struct.unpack_from("<I", b, pos + 9 + 28)[0]
            data = pos + 9 + 32 + comp_len + 8
            regions += [(pos, data, "chunk header"), (data, end, "chunk compressed records")]
        else:
            regions.append((pos, end, name))
        summary |= op == 15
        pos = end
    regions.append((len(b) - 8, len(b), "trailing magic"))
    return regions


def region_at(regions, offset):
    return next((f"{n} @{s}" for s, e, n in regions if s <= offset < e), "beyond the records")


def mcap_cases(work, demo):
    b = demo.read_bytes()
    regs = mcap_regions(b)
    first = lambda name: next(r for r in regs if r[2] == name)
    chunk, data, meta, dend = first("chunk header"), first("chunk compressed records"), first("metadata"), first("data end")
    cases = []

    def add(name, blob, expected="invalid", task="push_buttons", note=""):
        path = write(work / "mcap" / name / f"{name}.mcap", blob)
        args = ["train", "--task", task, "--demos", path.parent, "--steps", "1", "--out", work / "mcap_out" / name]
        cases.append(Case("mcap", name, expected, args, [f"{name}.mcap"], timeout=60, note=note))

    add("control_intact", b, "valid")
    add("wrong_task_open_drawer", b, task="open_drawer", note="a push_buttons demo given to --task open_drawer")
    add("empty_file", b"")
    add("not_mcap_text", "episode,seed\n0,0\n" * 50)
    # Names say where, not at which byte, so that runs of two builds (demos of other sizes) line up.
    cuts = {"magic_only": 8, "in_first_chunk": 100, "before_metadata": meta[0], "before_data_end": dend[0],
            "no_trailing_magic": len(b) - 8, "last_byte": len(b) - 1}
    cuts.update({f"at_{p}pct": len(b) * p // 100 for p in (10, 30, 50, 70, 90)})
    for name, at in cuts.items():
        add(f"truncated_{name}", b[:at], note=f"cut at byte {at}, in {region_at(regs, at)}")
    flips = {f"at_{100 * k // 12 + 4:02d}pct": len(b) * (2 * k + 1) // 24 for k in range(12)}
    flips.update({"leading_magic": 2, "header_profile_length": 8 + 9 + 2, "chunk_record_length": chunk[0] + 3,
                  "chunk_uncompressed_size": chunk[0] + 9 + 16 + 2, "chunk_compression_name": chunk[0] + 9 + 32 + 1,
                  "chunk_data_first_byte": data[0], "chunk_data_byte_200": data[0] + 200,
                  "metadata_middle": (meta[0] + meta[1]) // 2, "data_end_crc": dend[0] + 9,
                  "summary_schema": first("summary schema")[0] + 20, "footer": len(b) - 8 - 10,
                  "trailing_magic": len(b) - 3})
    for k, (name, at) in enumerate(flips.items()):
        x = bytearray(b)
        x[at] ^= 1 << (k % 8)
        where = region_at(regs, at)
        harm = ("; the reader does not check this region" if re.match(r"summary|footer|data end", where)
                else "; the chunk's CRC would catch it, but it is not checked" if "compressed" in where else "")
        add(f"bitflip_{name}", bytes(x), note=f"bit {k % 8} of byte {at}, in {where}{harm}")
    for name, at in {"middle": len(b) // 2, "metadata": meta[0], "first_chunk_data": data[0]}.items():
        add(f"zero64_{name}", b[:at] + bytes(64) + b[at + 64:], note=f"from byte {at}, in {region_at(regs, at)}")
    add("append_garbage", b + noise(1024, "append"), note="1 KiB after the trailing magic, which the reader ignores")
    add("append_second_copy", b + b, note="the file twice; the reader stops at the first trailing magic")
    return cases


# ---------------------------------------------------------------- config cases

CPU_SMALL = dict(levels=2, scene_res=24, crop_res=9, rotation_recursion=0, features=16, unet_channels=[16, 32],
                 workspace=1.0, in_channels=7, head_hidden=64, mask_weight=1.0, align_top_down=True, use_mask=True, augment=True,
                 learning_rate=1e-3, batch_size=4)


def config_cases(work, demos):
    cases = []

    def add(name, text, expected="invalid", key=None, note=""):
        path = write(work / "config" / f"{name}.json", text)
        args = ["train", "--task", "push_buttons", "--demos", demos, "--config", path, "--steps", "2",
                "--out", work / "config_out" / name]
        cases.append(Case("config", name, expected, args, [f"{name}.json"] + ([key] if key else []),
                          timeout=120, note=note))

    def cfg(**over):
        return json.dumps({**CPU_SMALL, **over}, indent=1)

    add("control_cpu_small", cfg(), "valid")
    add("control_levels_1", cfg(levels=1, scene_res=12), "valid", note="the single-level ablation at 12^3")
    add("control_levels_1_res24", cfg(levels=1), "valid", note="the single-level ablation at 24^3 (slow, maybe not hung)")
    add("control_no_augment_no_mask", cfg(augment=False, use_mask=False), "valid")
    values = [("batch_size", 0), ("head_hidden", 0), ("unet_channels", []), ("unet_channels", [0, 16]),
              ("unet_channels", [16, 0]), ("scene_res", 0), ("scene_res", 100000), ("scene_res", 25),
              ("crop_res", 99999), ("crop_res", 0), ("crop_res", 8), ("rotation_recursion", 10),
              ("learning_rate", 1e30), ("learning_rate", "NaN"), ("learning_rate", -1), ("learning_rate", 0),
              ("levels", 0), ("levels", 10), ("features", 0), ("in_channels", 0), ("in_channels", 3),
              ("workspace", 0), ("workspace", -1), ("mask_weight", -1), ("batch_size", -1),
              ("scene_res", "big"), ("scene_res", 1.5), ("unet_channels", "16"), ("use_mask", "yes")]
    for key, v in values:
        slug = re.sub(r"[^\w.]+", "_", json.dumps(v).replace("-", "neg")).strip("_") or "empty"
        add(f"{key}_{slug}", cfg(**{key: v}), key=key,
            note="loss may overflow to NaN" if v == 1e30 else "")
    add("learning_rate_NaN_token", cfg().replace('"learning_rate": 0.001', '"learning_rate": NaN'), key="learning_rate")
    add("learning_rate_Infinity_token", cfg().replace('"learning_rate": 0.001', '"learning_rate": Infinity'),
        key="learning_rate")
    add("unknown_key", cfg(learnig_rate=0.1), key="learnig_rate", note="a misspelt key silently ignored")
    add("missing_key_levels", json.dumps({k: v for k, v in CPU_SMALL.items() if k != "levels"}), key="levels")
    add("duplicate_key", cfg().replace('"levels": 2', '"levels": 2, "levels": 1'), key="levels")
    add("trailing_comma", cfg()[:-2] + ",\n}")
    add("json_array", "[2, 24, 9]")
    add("not_json", "levels = 2\nscene_res = 24\n")
    add("empty_file", "")
    cases.append(Case("config", "dev_zero", "invalid", ["train", "--task", "push_buttons", "--demos", demos,
                                                        "--config", "/dev/zero", "--steps", "2", "--out",
                                                        work / "config_out" / "dev_zero"], ["/dev/zero"]))
    return cases


# ---------------------------------------------------------------- CLI cases

def cli_cases(work, demos, shards, ckpt):
    cases, d = [], work / "cli"
    d.mkdir(parents=True, exist_ok=True)
    afile = write(d / "afile.txt", "a regular file\n")

    def add(name, args, names, expected="invalid", timeout=60, note=""):
        cases.append(Case("cli", name, expected, [str(a) for a in args], names, timeout=timeout, note=note))

    def cmd(sub, base, *over):  # a subcommand with base options, any of them overridden ("--flag", None: no value)
        opts = {**base, **dict(zip(over[::2], over[1::2]))}
        return sub.split() + [x for kv in opts.items() for x in kv if x is not None]

    EV = {"--task": "push_buttons", "--episodes": "1", "--jobs": "1"}
    add("eval_control", cmd("eval", EV, "--out", d / "eval_control"), [], "valid")
    for name, over, names in [
        ("eval_duplicate_task", ["--task", "open_drawer,open_drawer"], ["open_drawer"]),
        ("eval_episodes_0", ["--episodes", "0"], ["episodes"]), ("eval_jobs_0", ["--jobs", "0"], ["jobs"]),
        ("eval_episodes_negative", ["--episodes", "-1"], ["episodes", "-1"]),
        ("eval_seed_negative", ["--seed", "-5"], ["seed", "-5"]), ("eval_jobs_abc", ["--jobs", "abc"], ["jobs", "abc"]),
        ("eval_task_nosuchtask", ["--task", "nosuchtask"], ["nosuchtask"]), ("eval_task_empty", ["--task", ""], ["task"]),
        ("eval_policy_nosuch", ["--policy", "nosuch"], ["nosuch"]),
        ("eval_policy_transporter_missing", ["--policy", f"transporter:{d / 'nockpt'}"], ["nockpt"]),
        ("eval_policy_replay_missing", ["--policy", f"replay:{d / 'nodemos'}"], ["nodemos"]),
        ("eval_shard_2_of_2", ["--shard", "2/2"], ["shard", "2/2"]), ("eval_shard_0_of_0", ["--shard", "0/0"], ["shard"]),
        ("eval_shard_abc", ["--shard", "abc"], ["shard", "abc"]), ("eval_shards_0", ["--shards", "0"], ["shard"]),
        ("eval_variation_99", ["--variation", "99"], ["variation", "99"]),
        ("eval_variation_negative", ["--variation", "-1"], ["variation", "-1"]),
        ("eval_out_under_a_file", ["--out", afile / "x"], ["afile.txt"]),
    ]:
        add(name, cmd("eval", {**EV, "--out": d / name}, *over), names)
    s0, s1, other = shards
    add("merge_control", ["results", "merge", s0, s1, "--out", d / "merged"], [], "valid")
    add("merge_one_shard", ["results", "merge", s0, "--out", d / "m1"], ["shard", "episodes", s0.name])
    add("merge_same_shard_twice", ["results", "merge", s0, s0, "--out", d / "m2"], ["shard", s0.name])
    add("merge_different_runs", ["results", "merge", s0, other, "--out", d / "m3"], ["run", other.name, s0.name])
    add("merge_no_folders", ["results", "merge", "--out", d / "m4"], ["folder", "dir"])
    add("merge_missing_folder", ["results", "merge", s0, d / "nofolder", "--out", d / "m5"], ["nofolder"])
    for name in ["garbage_line", "truncated_line", "no_run_json", "dev_zero"]:
        f, jsonl = d / f"shard0_{name}", d / f"shard0_{name}" / "episodes.jsonl"
        shutil.rmtree(f, ignore_errors=True)
        shutil.copytree(s0, f)
        if name == "garbage_line":
            jsonl.write_bytes(jsonl.read_bytes() + b"{not json\n")
        elif name == "truncated_line":
            jsonl.write_bytes(jsonl.read_bytes()[:-40])
        elif name == "no_run_json":
            (f / "run.json").unlink()
        else:
            jsonl.unlink()
            os.symlink("/dev/zero", jsonl)
        add(f"merge_{name}", ["results", "merge", f, s1, "--out", d / f"m_{name}"],
            ["episodes.jsonl", "run.json", f.name], timeout=20)
        if name in ("garbage_line", "dev_zero"):
            add(f"eval_resume_{name}", cmd("eval", EV, "--episodes", "2", "--shard", "0/2", "--resume", None,
                                           "--out", f), ["episodes.jsonl", f.name], timeout=20)
    DM = {"--task": "push_buttons", "--episodes": "1"}
    for i, (name, over, names) in enumerate([
        ("demos_episodes_0", ["--episodes", "0"], ["episodes", "nothing"]),
        ("demos_task_nosuchtask", ["--task", "nosuchtask"], ["nosuchtask"]),
        ("demos_size_0", ["--size", "0"], ["size"]), ("demos_dense_every_0", ["--dense-every", "0"], ["dense"]),
        ("demos_split_nosuch", ["--split", "nosuch"], ["split", "nosuch"]),
        ("demos_variation_99", ["--variation", "99"], ["variation", "99"]),
    ]):
        add(name, cmd("demos", {**DM, "--out": d / f"demos{i}"}, *over), names,
            note="must say that nothing was recorded" if i == 0 else "")
    TR = {"--task": "push_buttons", "--demos": demos, "--steps": "1"}
    (d / "emptydemos").mkdir(exist_ok=True)
    for i, (name, over, names) in enumerate([
        ("train_task_nosuchtask", ["--task", "nosuchtask"], ["nosuchtask"]),
        ("train_demos_missing", ["--demos", d / "nodemos"], ["nodemos"]),
        ("train_demos_empty_folder", ["--demos", d / "emptydemos"], ["emptydemos"]),
        ("train_config_nosuch_preset", ["--config", "huge"], ["huge"]),
        ("train_steps_negative", ["--steps", "-1"], ["steps", "-1"]),
        ("train_out_is_a_file", ["--out", afile], ["afile.txt"]),
    ]):
        add(name, cmd("train", {**TR, "--out": d / f"t{i}"}, *over), names)
    for name, what in [("state_garbage", "state.json"), ("config_garbage", "config.json"),
                       ("model_truncated", "model.bpk"), ("model_missing", "model.bpk")]:
        c = d / f"ckpt_{name}"
        shutil.rmtree(c, ignore_errors=True)
        shutil.copytree(ckpt, c)
        if name == "model_missing":
            (c / what).unlink()
        elif name == "model_truncated":
            (c / what).write_bytes((c / what).read_bytes()[:1000])
        else:
            (c / what).write_text("{garbage")
        add(f"eval_{name}", cmd("eval", EV, "--policy", f"transporter:{c}", "--out", d / f"e_{name}"), [what, c.name])
        add(f"train_resume_{name}", cmd("train", TR, "--out", c, "--resume", None), [what, c.name])
    add("eval_checkpoint_control", cmd("eval", EV, "--policy", f"transporter:{ckpt}", "--out", d / "e_ckpt"), [],
        "valid")
    ur5 = REPO / "scenes" / "ur5" / "ur5.urdf"
    add("robot_fk_nan", ["robot", "--fk", "NaN,0,0,0,0,0"], ["fk", "NaN"])
    add("robot_fk_inf", ["robot", "--fk", "1e309,0,0"], ["fk", "1e309", "inf"])
    add("robot_fk_abc", ["robot", "--fk", "abc"], ["fk", "abc"])
    add("robot_fk_too_many", ["robot", "--urdf", ur5, "--fk", ",".join(["0"] * 30)], ["fk", "30"])
    add("robot_link_nosuch", ["robot", "--link", "nosuchlink", "--fk", "0"], ["nosuchlink"])
    add("run_demo_task_nosuchtask", ["run-demo", "--task", "nosuchtask"], ["nosuchtask"])
    add("run_demo_variation_99", ["run-demo", "--task", "push_buttons", "--variation", "99"], ["variation", "99"])
    return cases


# ---------------------------------------------------------------- setup, report

def setup(kt, work, env):
    """Valid demos, a checkpoint and shard folders for the other classes."""
    demos = work / "demos"
    log = []

    def must(args, what, timeout=300):
        rc, to, secs, out, err = run(kt, args, work, timeout, env)
        log.append(f"{what}: exit {rc} in {secs:.1f} s")
        if rc != 0 or to:
            raise RuntimeError(f"setup: {what} failed (exit {rc}): {(err or out).strip()[-500:]}")

    if not list(demos.rglob("*.mcap")):
        must(["demos", "--task", "push_buttons", "--episodes", "2", "--out", demos], "record 2 demos")
    ckpt = work / "ckpt"
    if not (ckpt / "model.bpk").exists():
        must(["train", "--task", "push_buttons", "--demos", demos, "--steps", "1", "--out", ckpt], "train 1 step")
    shards = []
    for name, extra in [("shard0", ["--shard", "0/2"]), ("shard1", ["--shard", "1/2"]),
                        ("other_run_shard1", ["--shard", "1/2", "--seed", "7"])]:
        out = work / "shards" / name
        shutil.rmtree(out, ignore_errors=True)
        must(["eval", "--task", "push_buttons", "--episodes", "2", "--jobs", "1", "--out", out] + extra, f"eval {name}")
        shards.append(out)
    return demos, sorted(demos.rglob("*.mcap"))[0], ckpt, shards, log


def summarize(results):
    summary = {}
    for r in results:
        s = summary.setdefault(r["class"], {"tried": 0, **{o: 0 for o in OUTCOMES}})
        s["tried"] += 1
        s[r["outcome"]] += 1
    return summary


def markdown(summary, results, kt):
    cols = ["tried"] + OUTCOMES
    lines = [f"# kt robustness: {kt}", "", "| class | " + " | ".join(c.replace("_", " ") for c in cols) + " |",
             "|---|" + "---:|" * len(cols)]
    total = {c: sum(s[c] for s in summary.values()) for c in cols}
    for cls, s in list(summary.items()) + [("**all**", total)]:
        lines.append(f"| {cls} | " + " | ".join(str(s[c]) for c in cols) + " |")
    for outcome in ["panic", "abort", "hang", "accepted_wrongly", "rejected_valid", "refused_unclear"]:
        rows = [r for r in results if r["outcome"] == outcome]
        if rows:
            lines += ["", f"## {outcome.replace('_', ' ')} ({len(rows)})", "",
                      "| class | case | exit | s | message | note |", "|---|---|---:|---:|---|---|"]
            for r in rows:
                msg = r["stderr_first_line"].replace("|", "\\|")[:160]
                lines.append(f"| {r['class']} | {r['name']} | {r['exit_code']} | {r['seconds']:.1f} | {msg} | "
                             f"{r['note'].replace('|', '/')} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kt", required=True, type=Path)
    ap.add_argument("--work", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--md", type=Path)
    ap.add_argument("--only", help="comma-separated classes to run (urdf,mcap,config,cli)")
    ap.add_argument("--scenes", type=Path, default=REPO / "scenes", help="folder of URDF files to mutate")
    a = ap.parse_args()
    kt, work = a.kt.resolve(), a.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k != "ROS_PACKAGE_PATH"}
    env.update(XDG_RUNTIME_DIR="/tmp", RAYON_NUM_THREADS="1", RUST_BACKTRACE="0")
    only = set(a.only.split(",")) if a.only else {"urdf", "mcap", "config", "cli"}

    cases, notes = [], [f"{p.relative_to(a.scenes)} sha256 {hashlib.sha256(p.read_bytes()).hexdigest()[:16]}"
                        for p in sorted(a.scenes.rglob("*.urdf"))]
    if "urdf" in only:
        cases += urdf_cases(work, a.scenes)
    if only - {"urdf"}:
        try:
            demos, demo, ckpt, shards, log = setup(kt, work, env)
            notes += log
        except RuntimeError as e:  # without demos only the URDF class can run
            print(e, file=sys.stderr)
            notes.append(str(e))
            only = set()
        if "mcap" in only:
            cases += mcap_cases(work, demo)
        if "config" in only:
            cases += config_cases(work, demos)
        if "cli" in only:
            cases += cli_cases(work, demos, shards, ckpt)
    assert len({(c.cls, c.name) for c in cases}) == len(cases), "duplicate case names"

    results, start = [], time.monotonic()
    for i, c in enumerate(cases):
        rc, timed_out, secs, out, err = run(kt, c.args, work, c.timeout, env)
        outcome, msg, note = classify(c, rc, timed_out, secs, out, err)
        note = "; ".join(x for x in (c.note, note) if x)
        results.append({"class": c.cls, "name": c.name, "expected": c.expected, "outcome": outcome,
                        "exit_code": rc, "seconds": round(secs, 3), "note": local(note, work),
                        "stderr_first_line": local(msg[:300], work),
                        "command": local(" ".join(["kt"] + [str(x) for x in c.args]), work)})
        print(f"[{i + 1}/{len(cases)}] {c.cls:6} {c.name:40} {outcome:16} exit {rc:4} {secs:6.1f} s  {msg[:90]}",
              flush=True)
    summary = summarize(results)
    report = dict(kt=str(kt), work=str(work), seconds=round(time.monotonic() - start, 1), inputs=notes,
                  summary=summary, cases=results)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(report, indent=1) + "\n")
    md = markdown(summary, results, kt)
    if a.md:
        a.md.parent.mkdir(parents=True, exist_ok=True)
        a.md.write_text(md)
    print(md.split("\n## ")[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
