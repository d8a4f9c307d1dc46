r"""A URDF file -> a serial chain `Model` (model.py), with every bad input a `UrdfError`.

Reading. The file is read once and parsed by lxml with entity resolution, DTD
loading and network access off; a DOCTYPE is refused (no entities, so nothing else is ever
read). The checked tree, less its visuals and collisions, goes to yourdfpy (``URDF.load``, scene graphs off,
meshes off, the null filename handler): no mesh or other file is opened. yourdfpy falls back
to a recovering parser on broken XML and fills missing numbers with defaults (``ixx="1"``), so
the strict parse, the presence of ``<mass>`` and the six inertia attributes are checked here.
Size: over MAX_BYTES (1 MiB; example-robot-data's largest URDF is 0.2 MB) or MAX_LINKS (500)
links or joints is refused first, naming the size: `psmc plant import` of a 1 MiB file (20 000
visuals) takes about 3 s more than of a small one, and a 5 MB file is refused within 1 s.

The chain. From ``base`` (default: the root link) to ``tip`` (default: follow the only child
joint whose subtree moves and carries mass, until none does). Fixed joints merge their child link into the
parent body (masses, centres of mass and inertias combined). Off the base-tip path:

- a subtree hanging on fixed joints only is rigid: merged into the body it hangs on;
- a subtree behind a moving joint that carries no mass (frames, sensors) is dropped;
- a subtree behind a moving joint that carries mass is refused (a branching tree where a
  chain is asked), naming the joint: its motion would change the chain's dynamics; with
  ``lock_branches`` it is held at $q = 0$ and merged as if fixed (a gripper's fingers).
Links above the base are the world (fixed) and are ignored.

Masses. A link without ``<inertial>``, or with mass 0 and an all-zero inertia, is a massless
frame. Refused, naming the link and its values: a missing ``<mass>``/``<inertia>`` attribute,
what `model.inertia_problem` refuses ($\mathrm{mass} < 0$; mass 0 with an inertia; an inertia not positive
definite or whose principal moments break the triangle inequality, relative tolerance 1e-9),
and a moving body (a joint's child link with everything fixed to it) of zero mass: M(q) singular.

Limits (`model.read_limits`). $\mathrm{lower} > \mathrm{upper}$, a negative velocity or effort: refused.
$\mathrm{lower} = \mathrm{upper}$ (the double pendulum of example-robot-data), ``effort="0"``, ``velocity="0"`` (or absent on a revolute
or prismatic joint, where the URDF spec requires them): read as "no limit" (None), with a warning naming the
joint (a 0 there most often means "unknown"; refusing it would refuse common URDFs), one line on stderr,
``psmc: warning: FILE: joint 'j' <limit>: ...``, once per file (contents) and joint in a process.
"""
from __future__ import annotations

import copy
import io
import math
from pathlib import Path

import numpy as np
from lxml import etree

from .chain import joint_path, merged_chain
from .model import JOINT_TYPES, Body, Model, inertia_problem, rpy_matrix
from .urdf_paths import UrdfError, UrdfPathError, check_mesh_path, resolve_urdf  # noqa: F401 (the last two: re-exported)

MAX_BYTES = 1024 * 1024
"""The largest URDF file read [bytes] (1 MiB)."""
MAX_LINKS = 500
"""The most ``<link>`` elements, and the most ``<joint>`` elements, a URDF may have."""
XACRO_NS = "http://wiki.ros.org/xacro"
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
# the numeric attributes yourdfpy converts (with a bare ValueError): checked first, naming the element
_NUMBERS = {"origin": ("xyz", "rpy"), "axis": ("xyz",), "limit": ("lower", "upper", "velocity", "effort"),
            "mass": ("value",), "inertia": _INERTIA, "mimic": ("multiplier", "offset")}


def load(path: str | Path, *, base: str | None = None, tip: str | None = None, overrides: dict | None = None,
         gravity: tuple[float, float, float] | None = None, lock_branches: bool = False) -> Model:
    """The Model of the chain ``base`` -> ``tip`` of the URDF at ``path``.

    Args:
        path: The URDF file (not xacro).
        base: The chain's base link (None: the tree's root link).
        tip: Its tip link (None: follow the only moving, massive child; the module docstring).
        overrides: {link name: {"mass": kg}} applied to the URDF's links before merging (a controller's
            model with a mismatch); a new mass scales the link's rotational inertia by $m_{new}/m$.
        gravity: 3 numbers in the base frame (None: the Model's default).
        lock_branches: Hold a moving joint off the chain at $q = 0$ and merge it like a fixed one (a
            gripper's fingers), instead of refusing it when its branch carries mass.

    Returns:
        The chain's Model, its moving joints each with its merged body.

    Raises:
        UrdfError: The file, its tree or the chain is refused (the message names the element).
    """
    path = Path(path)
    fail = _failer(path)
    root = _parse(path, fail)
    robot = _yourdfpy(root, path, fail)
    links, joints = _graph(root, robot, fail)
    bodies = _bodies(root, fail)
    for link, changes in (overrides or {}).items():
        bodies[link] = _override(link, changes, bodies, fail)
    base = base or _root(links, joints, fail)
    if base not in links:
        fail(f"base link {base!r}", "no such link")
    path_joints = joint_path(base, tip, links, joints, bodies, fail)
    chain = merged_chain(path_joints, joints, bodies, fail, lock_branches, path)
    model = Model(name=root.get("name") or path.stem, joints=tuple(chain), base=base,
                  tip=joints[path_joints[-1]].child if path_joints else base, source=str(path))
    return model if gravity is None else model.with_gravity(gravity)


def _failer(path):
    def fail(element, problem):
        raise UrdfError(f"{path.name}: {element}: {problem}")
    return fail


def _parse(path, fail):
    """The strictly parsed <robot> element; refuses xacro, DOCTYPEs and paths out of the folder."""
    if path.suffix == ".xacro":
        fail("file", "a xacro file: expand it first (xacro FILE.urdf.xacro > FILE.urdf)")
    if not path.is_file():
        fail("file", "no such file")
    size = path.stat().st_size
    if size > MAX_BYTES:
        fail("file", f"{size} bytes ({size / 2**20:.1f} MiB): at most {MAX_BYTES} bytes ({MAX_BYTES / 2**20:g} MiB) are read")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                             remove_comments=True, remove_pis=True)
    try:
        tree = etree.parse(io.BytesIO(path.read_bytes()), parser)
    except etree.XMLSyntaxError as error:
        fail("XML", f"malformed: {error}")
    if tree.docinfo.doctype:
        fail("XML", "a DOCTYPE (DTD, entities) is not allowed in a URDF")
    root = tree.getroot()
    if root.tag != "robot":
        fail(f"<{root.tag}>", "the root element must be <robot>")
    for tag in ("link", "joint"):
        if len(root.findall(tag)) > MAX_LINKS:
            fail("<robot>", f"{len(root.findall(tag))} <{tag}> elements in {size} bytes: at most {MAX_LINKS} are read")
    meshes, real_dirs = set(), {}     # checked mesh filenames, real folders; _where only on a failure (a large file's time)
    for element in root.iter():
        if not isinstance(element.tag, str):
            fail(_where(element), "entity references are not allowed")
        if etree.QName(element).namespace == XACRO_NS or element.tag.startswith("xacro"):
            fail(_where(element), "unexpanded xacro: run xacro on the file first")
        for name, value in element.attrib.items():
            if "${" in value or "$(" in value:
                fail(f"{_where(element)} {name}={value!r}", "unexpanded xacro expression: run xacro on the file first")
        for name in _NUMBERS.get(element.tag, ()):
            if element.get(name) is not None:
                for part in element.get(name).split() or [""]:
                    _number(part, lambda e=element, n=name: f"{_where(e)} {n}", fail)
        if element.tag == "mesh" and element.get("filename", "") not in meshes:
            check_mesh_path(element.get("filename", ""), path, lambda p, e=element: fail(_where(e), p), real_dirs)
            meshes.add(element.get("filename", ""))
    return root


def _where(element):
    """``<tag name='n'>``, or for an unnamed element ``<tag> of <link name='n'>``, and the line."""
    name = element.get("name")
    owner = None if name else next((a for a in element.iterancestors() if a.get("name") and a.tag != "robot"), None)
    of = f" of <{owner.tag} name={owner.get('name')!r}>" if owner is not None else ""
    return f"<{element.tag}{f' name={name!r}' if name else ''}>{of} (line {element.sourceline})"


def _yourdfpy(root, path, fail):
    """yourdfpy's Robot for the checked tree without its <visual>s and <collision>s (unused: the
    dynamics need none, and parsing thousands of them dominated a large file's time)."""
    import yourdfpy

    bare = copy.deepcopy(root)
    for element in bare.findall("link/visual") + bare.findall("link/collision"):
        element.getparent().remove(element)
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(etree.tostring(bare)), build_scene_graph=False,
                                  build_collision_scene_graph=False, load_meshes=False,
                                  load_collision_meshes=False, filename_handler=yourdfpy.filename_handler_null)
    except Exception as error:  # yourdfpy raises KeyError, AttributeError, ValueError on broken files
        fail("URDF", f"cannot be read ({type(error).__name__}: {error})")
    return urdf.robot


def _graph(root, robot, fail):
    """{link name}, {joint name: yourdfpy Joint}; refuses unknown types, mimic and closed loops."""
    links = {link.name for link in robot.links}
    if len(links) != len(robot.links):
        fail("<link>", "two links have the same name")
    joints, parent_of = {}, {}
    for element, joint in zip(root.findall("joint"), robot.joints):
        where = _where(element)
        if joint.name in joints:
            fail(where, "two joints have the same name")
        if joint.type not in JOINT_TYPES + ("fixed",):
            known = joint.type in ("floating", "planar")
            fail(where, f"{'unsupported' if known else 'unknown'} joint type {joint.type!r} "
                        f"(allowed: {', '.join(JOINT_TYPES + ('fixed',))})")
        for role in ("parent", "child"):
            if getattr(joint, role) not in links:
                fail(where, f"its {role} link {getattr(joint, role)!r} does not exist")
        if joint.child in parent_of:
            fail(where, f"link {joint.child!r} is also the child of joint {parent_of[joint.child]!r}: a closed loop")
        parent_of[joint.child] = joint.name
        joints[joint.name] = joint
    for link in links:       # a cycle: walking up never reaches a root
        seen, current = set(), link
        while current in parent_of:
            if current in seen:
                fail(f"link {link!r}", "its joints form a closed loop")
            seen.add(current)
            current = joints[parent_of[current]].parent
    return links, joints


def _root(links, joints, fail):
    children = {j.child for j in joints.values()}
    roots = sorted(links - children)
    if len(roots) != 1:
        fail("<robot>", f"one root link expected, found {len(roots)}: {', '.join(roots) or 'none'}")
    return roots[0]


def _bodies(root, fail):
    """{link name: Body in the link's frame}; see the module docstring for what is refused."""
    bodies = {}
    for element in root.findall("link"):
        where = _where(element)
        inertial = element.find("inertial")
        if inertial is None:
            bodies[element.get("name")] = Body.empty()
            continue
        mass_element, inertia_element = inertial.find("mass"), inertial.find("inertia")
        if mass_element is None or mass_element.get("value") is None:
            fail(where, "<inertial> without <mass value=...>")
        if inertia_element is None:
            fail(where, "<inertial> without <inertia>")
        mass = _number(mass_element.get("value"), f"{where} <mass value>", fail)
        values = []
        for name in _INERTIA:
            if inertia_element.get(name) is None:
                fail(where, f"<inertia> without {name}")
            values.append(_number(inertia_element.get(name), f"{where} <inertia {name}>", fail))
        xx, xy, xz, yy, yz, zz = values
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        origin = inertial.find("origin")
        xyz, rpy = _origin(origin, where, fail)
        problem = inertia_problem(mass, inertia)
        if problem:
            fail(where, f"{problem} (mass {mass:g}, inertia {' '.join(f'{n}={v:g}' for n, v in zip(_INERTIA, values))})")
        R = rpy_matrix(rpy)
        bodies[element.get("name")] = Body(mass, xyz, R @ inertia @ R.T)
    return bodies


def _number(text, where, fail):
    """float(text), finite, else a failure at ``where`` (a string, or a function giving it)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        fail(where() if callable(where) else where, f"not a number: {text!r}")
    if not math.isfinite(value):
        fail(where() if callable(where) else where, f"not finite: {text!r}")
    return value


def _origin(element, where, fail):
    if element is None:
        return np.zeros(3), np.zeros(3)
    out = []
    for name in ("xyz", "rpy"):
        parts = element.get(name, "0 0 0").split()
        if len(parts) != 3:
            fail(f"{where} <origin {name}>", f"3 numbers expected, got {element.get(name)!r}")
        out.append(np.array([_number(p, f"{where} <origin {name}>", fail) for p in parts]))
    return out


def _override(link, changes, bodies, fail):
    if link not in bodies:
        fail(f"model override {link!r}", f"no such link (links: {', '.join(sorted(bodies))})")
    body = bodies[link]
    for key, value in changes.items():
        if key != "mass":
            fail(f"model override {link}.{key}", "only mass can be set")
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            fail(f"model override {link}.mass", f"must be a finite number > 0, got {value!r}")
        if body.mass == 0:
            fail(f"model override {link}.mass", "the link is massless in the URDF (no inertia to scale)")
        body = Body(float(value), body.com, body.inertia * (value / body.mass))
    return body
