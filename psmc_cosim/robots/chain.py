"""The serial chain of a URDF's tree, from its base link to its tip (`urdf.load` reads the tree):
the path's joints (`joint_path`) and its moving Joints, each with its merged body (`merged_chain`);
urdf.py's docstring says what is merged, dropped and refused. Every problem goes to ``fail(element,
problem)``, which raises the `UrdfError` naming the file."""
from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

import numpy as np

from .model import MAX_JOINTS, Body, Joint, read_limits


def _children(joints):
    return {parent: [name for name, j in joints.items() if j.parent == parent] for parent in {j.parent for j in joints.values()}}


def _below(link, joints, children):
    """The joints of the subtree below ``link`` (a walk, not a recursion: a deep tree is allowed)."""
    out, stack = [], [link]
    while stack:
        names = children.get(stack.pop(), [])
        out += names
        stack += [joints[j].child for j in names]
    return out


def _moves(link, joints, children):
    """Whether the subtree below ``link`` has a moving joint."""
    return any(joints[j].type != "fixed" for j in _below(link, joints, children))


def joint_path(base, tip, links, joints, bodies, fail):
    """The joint names from ``base`` to ``tip`` (default tip: see the module docstring)."""
    children = _children(joints)
    if tip is None:
        path, link = [], base
        while True:
            moving = [j for j in children.get(link, []) if (joints[j].type != "fixed" or _moves(joints[j].child, joints, children))
                      and _subtree_mass(joints[j].child, joints, children, bodies) > 0]
            if not moving:
                break
            if len(moving) > 1:
                fail(f"link {link!r}", f"the tree branches here (joints {', '.join(moving)}): name the --tip")
            path.append(moving[0])
            link = joints[moving[0]].child
        return path
    if tip not in links:
        fail(f"tip link {tip!r}", "no such link")
    parent = {j.child: name for name, j in joints.items()}
    path, link = [], tip
    while link != base:
        if link not in parent:
            fail(f"tip link {tip!r}", f"not below the base link {base!r}")
        path.append(parent[link])
        link = joints[parent[link]].parent
    return path[::-1]


def merged_chain(path, joints, bodies, fail, lock=False, source=""):
    """The moving Joints of the path, each with its merged body (fixed links folded in)."""
    children = _children(joints)
    on_path = set(path)
    chain, pending, body = [], None, Body.empty()
    R, p = np.eye(3), np.zeros(3)            # the current link's frame in the current body's frame
    links_on_path = [joints[path[0]].parent] + [joints[j].child for j in path] if path else []
    for k, link in enumerate(links_on_path):
        body = body.merged(_rigid(link, joints, children, bodies, on_path, fail, lock).moved(R, p))
        if k == len(path):
            break
        joint = joints[path[k]]
        origin = np.asarray(joint.origin if joint.origin is not None else np.eye(4), dtype=float)
        R_next, p_next = R @ origin[:3, :3], R @ origin[:3, 3] + p
        if joint.type == "fixed":
            R, p = R_next, p_next
            continue
        if pending is not None:
            chain.append(_finish(pending, body, fail, source))
        pending = (joint, R_next, p_next)
        body, R, p = Body.empty(), np.eye(3), np.zeros(3)
    if pending is None:
        fail("chain", "no moving joint between the base and the tip")
    chain.append(_finish(pending, body, fail, source))
    if len(chain) > MAX_JOINTS:
        fail("chain", f"{len(chain)} moving joints; at most {MAX_JOINTS} are supported")
    return chain


def _rigid(link, joints, children, bodies, on_path, fail, lock=False):
    """``link``'s body with every off-path subtree on fixed joints merged (in the link's frame);
    refuses an off-path moving subtree that carries mass (with ``lock``: merges it at q = 0)."""
    body = bodies[link]
    for name in children.get(link, []):
        if name in on_path:
            continue
        joint = joints[name]
        if joint.type != "fixed" and not lock:
            mass = _subtree_mass(joint.child, joints, children, bodies)
            if mass > 0:
                fail(f"joint {name!r}", f"a branch off the base-tip chain that carries {mass:g} kg: a chain "
                                        "is asked (choose another --tip, lock the branch at q = 0, or fix or remove it)")
            continue
        origin = np.asarray(joint.origin if joint.origin is not None else np.eye(4), dtype=float)
        sub = _rigid(joint.child, joints, children, bodies, on_path, fail, lock)
        body = body.merged(sub.moved(origin[:3, :3], origin[:3, 3]))
    return body


def _subtree_mass(link, joints, children, bodies):
    return bodies[link].mass + sum(bodies[joints[j].child].mass for j in _below(link, joints, children))


def _finish(pending, body, fail, source):
    joint, R, p = pending
    axis = np.asarray(joint.axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if not (math.isfinite(norm) and norm > 0):
        fail(f"joint {joint.name!r}", f"axis must be a non-zero vector, got {axis}")
    if joint.mimic is not None:
        fail(f"joint {joint.name!r}", "a mimic joint on the chain is not supported (each joint is a coordinate)")
    if body.mass <= 0:
        fail(f"joint {joint.name!r}", f"moves no mass (link {joint.child!r} and the links fixed to it are massless): "
                                      "M(q) would be singular")
    lower = upper = velocity = effort = None
    if (limit := joint.limit) is not None:
        problem, (lower, upper, velocity, effort), unknown = read_limits(joint.type, limit.lower, limit.upper,
                                                                         limit.velocity, limit.effort)
        if problem:
            fail(f"joint {joint.name!r} <limit>", problem)
        if unknown:
            _warn(source, f"joint {joint.name!r} <limit>: {'; '.join(unknown)} (read as unknown)")
    return Joint(name=joint.name, type=joint.type, rotation=R, translation=p, axis=axis / norm, body=body,
                 link=joint.child, lower=lower, upper=upper, velocity=velocity, effort=effort)


_WARNED = set()


def _warn(path, text):
    """One line on stderr, once per process for this file's contents (a copy beside a spec is the same) and text."""
    key = (hashlib.sha256(Path(path).read_bytes()).hexdigest(), text)
    if key not in _WARNED:
        _WARNED.add(key)
        print(f"psmc: warning: {Path(path).name}: {text}", file=sys.stderr)
