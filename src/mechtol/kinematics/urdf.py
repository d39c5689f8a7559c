"""Read the kinematic chain of a URDF file: joint origins, axes, types and limits.

Only what tolerance synthesis needs is read — the ``<joint>`` elements from the root link to
the tip link — with the standard library's XML parser: a URDF library (urdfpy, yourdfpy)
would bring meshes, trimesh and networkx along for the few numbers used here
(docs/robots.md).  Errors name the file and the line of the offending element.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ..errors import InputError
from .chains import Chain, Origin

__all__ = ["read_urdf"]


def _parse(path: Path) -> ET.Element:
    """Parse with expat, recording each element's line (ElementTree does not)."""
    from .._files import read_text

    text = read_text(path, "URDF")
    parser = expat.ParserCreate()
    stack = [ET.Element("document")]

    def start(tag: str, attrs: dict) -> None:
        el = ET.SubElement(stack[-1], tag, attrs)
        el.set("_line", str(parser.CurrentLineNumber))
        stack.append(el)

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        raise InputError(
            f"{path}:{exc.lineno}: not valid XML ({expat.ErrorString(exc.code)})"
        ) from None
    return stack[0][0]


LARGEST = {"xyz": 1e4, "rpy": 1e3}  # m, rad: beyond these a value is a typo, not a robot


def _vector(el: ET.Element | None, attr: str, default, path: Path, n: int = 3,
            largest: float = 1e4) -> tuple:  # fmt: skip
    if el is None or el.get(attr) is None:
        return tuple(default)
    text = el.get(attr, "")
    try:
        v = tuple(float(t) for t in text.split())
    except ValueError:
        v = ()
    if len(v) != n or not all(np.isfinite(v)):
        raise InputError(f"{path}:{el.get('_line')}: {attr}={text!r} must be {n} finite numbers")
    if max(map(abs, v)) > largest:
        raise InputError(f"{path}:{el.get('_line')}: {attr}={text!r}: a value beyond ±{largest:g} "
                         f"({'m' if attr == 'xyz' else 'rad'}) is not a robot's")  # fmt: skip
    return v


def _number(el: ET.Element | None, attr: str, default: float, path: Path) -> float:
    if el is None or el.get(attr) is None:
        return default
    try:
        v = float(el.get(attr))
    except ValueError:
        v = float("nan")
    if not np.isfinite(v) or abs(v) > 1e4:
        raise InputError(f"{path}:{el.get('_line')}: {attr}={el.get(attr)!r} must be a finite "
                         "number within ±1e4")  # fmt: skip
    return v


def read_urdf(path: str | Path, *, tip: str | None = None, name: str | None = None) -> Chain:
    """The chain from the root link to ``tip`` (default: the only leaf link).

    Parameters
    ----------
    path : str or Path
        The URDF file.
    tip : str, optional
        Link that carries the tool point (its frame origin).
    name : str, optional
        Name of the chain (default: the robot's name).

    Returns
    -------
    Chain
        Parameters ``{joint}.x, .y, .z, .roll, .pitch, .yaw``; revolute, continuous and
        prismatic joints are joint variables, fixed joints only add their origin.

    Raises
    ------
    InputError
        For a missing file, bad XML, a joint without parent or child, several roots or
        leaves when ``tip`` is not given, an unknown ``tip``, or bad numbers (file:line).
    """
    p = Path(path)
    root = _parse(p)
    if root.tag != "robot":
        raise InputError(f"{p}:{root.get('_line')}: the root element is <{root.tag}>, not <robot>")
    by_child: dict[str, ET.Element] = {}
    parents: set[str] = set()
    names: dict[str, str] = {}
    for j in root.findall("joint"):  # a <transmission>'s <joint name=…> is a reference
        where = f"{p}:{j.get('_line')}"
        if not (j.get("name") or "").strip():
            raise InputError(f"{where}: a joint without a name (its parameters are named "
                             "after it)")  # fmt: skip
        if j.get("name") in names:
            raise InputError(f"{where}: joint {j.get('name')!r} is defined twice (first at line "
                             f"{names[j.get('name')]})")  # fmt: skip
        names[j.get("name")] = j.get("_line")
        par, chi = j.find("parent"), j.find("child")
        if par is None or chi is None or not par.get("link") or not chi.get("link"):
            raise InputError(f"{where}: joint {j.get('name')!r} needs a parent and a child link")
        if chi.get("link") in by_child:
            first = by_child[chi.get("link")]
            raise InputError(f"{where}: link {chi.get('link')!r} is the child of two joints "
                             f"({first.get('name')!r} at line {first.get('_line')} and "
                             f"{j.get('name')!r}); a URDF is a tree")  # fmt: skip
        if j.find("mimic") is not None and j.get("type") != "fixed":
            raise InputError(f"{where}: joint {j.get('name')!r} mimics joint "
                             f"{j.find('mimic').get('joint')!r}; mimic joints are not free "
                             "and mechtol does not model them (make it fixed or remove the "
                             "mimic)")  # fmt: skip
        by_child[chi.get("link")] = j
        parents.add(par.get("link"))
    for link in root.findall("link"):
        if not (link.get("name") or "").strip():
            raise InputError(f"{p}:{link.get('_line')}: a link without a name")
    links = {link.get("name") for link in root.findall("link")} | parents | set(by_child)
    if tip is None:
        leaves = sorted(links - parents)
        if len(leaves) != 1:
            raise InputError(f"{p}: {len(leaves)} leaf links ({', '.join(leaves)}); choose the tip")
        tip = leaves[0]
    if tip not in links:
        raise InputError(f"{p}: unknown tip link {tip!r}; links: {', '.join(sorted(links))}")
    chain = []
    link = tip
    while link in by_child:
        j = by_child[link]
        chain.append(j)
        link = j.find("parent").get("link")
        if len(chain) > len(by_child):
            raise InputError(f"{p}: the joints form a loop")
    chain.reverse()
    joints, limits = [], []
    for j in chain:
        jtype = j.get("type", "")
        o = j.find("origin")
        origin = Origin(_vector(o, "xyz", (0, 0, 0), p, largest=LARGEST["xyz"]),
                        _vector(o, "rpy", (0, 0, 0), p, largest=LARGEST["rpy"]))
        axis = _vector(j.find("axis"), "xyz", (1, 0, 0), p)
        if jtype != "fixed" and not any(axis):
            raise InputError(f"{p}:{j.find('axis').get('_line')}: joint {j.get('name')!r}: the "
                             "axis xyz='0 0 0' has no direction")  # fmt: skip
        if jtype not in ("fixed", "revolute", "continuous", "prismatic"):
            raise InputError(f"{p}:{j.get('_line')}: joint {j.get('name')!r} has type {jtype!r}; "
                             "use revolute, continuous, prismatic or fixed")  # fmt: skip
        joints.append((j.get("name"), origin, axis, jtype))
        if jtype != "fixed":
            lim = j.find("limit")
            lo = _number(lim, "lower", -np.pi, p)
            hi = _number(lim, "upper", np.pi, p)
            if jtype != "continuous" and not lo <= hi:
                raise InputError(f"{p}:{lim.get('_line')}: joint {j.get('name')!r}: lower limit "
                                 f"{lo:g} > upper limit {hi:g}")  # fmt: skip
            limits.append((-np.pi, np.pi) if jtype == "continuous" else (lo, hi))
    if not limits:
        raise InputError(f"{p}: no moving joint between the root and {tip!r}")
    return Chain.from_origins(
        joints,
        name=name or root.get("name", p.stem),
        limits=np.array(limits),
        source=str(p),
    )
