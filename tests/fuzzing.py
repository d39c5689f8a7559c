"""Hypothesis strategies shared by the generative input tests: mutated study files and URDFs,
and the TOML writer they are written with."""

import json
import math
import tomllib

from hypothesis import strategies as st
from inputs import DH_STUDY, TINY_URDF, URDF_STUDY

NAMES = ["[/]", "[blink red]zz", "<script>x</script>", "$\\frac{a$", "a|b*c_", "\\", "", " ",
         "é ü 中", "a2", "*", "tool.z", "d1 "]  # fmt: skip
UNITS = ["0 um", "-5 um", "5 parsec", "1e400 mm", "nan um", "10 deg", "10", "um", "1 arcsec",
         "1e-30 m", "3 in"]  # fmt: skip

odd_values = st.one_of(
    st.booleans(),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e300, math.nan, math.inf, -math.inf, 0.5]),
    st.sampled_from(NAMES + UNITS),
    st.lists(st.sampled_from([0, 1.5, -2, "1 um", True]), max_size=4),
    st.lists(st.lists(st.sampled_from([0, 10, -90, 200]), max_size=4), max_size=3),
    st.dictionaries(st.sampled_from([*NAMES, "*", "a1"]), st.sampled_from(UNITS), max_size=2),
)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{json.dumps(k, ensure_ascii=False)} = {_toml_value(x)}"
                            for k, x in v.items()) + " }"  # fmt: skip


def to_toml(doc: dict) -> str:
    """Top-level keys, then one table per dict (nested dicts inline)."""
    head = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items()
            if not isinstance(v, dict)]  # fmt: skip
    body = []
    for k, v in doc.items():
        if isinstance(v, dict):
            body.append(f"[{json.dumps(k)}]")
            body += [f"{json.dumps(a, ensure_ascii=False)} = {_toml_value(b)}"
                     for a, b in v.items()]  # fmt: skip
    return "\n".join(head + body) + "\n"


def _paths(doc, prefix=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


@st.composite
def mutated_study(draw):
    base = draw(st.sampled_from(["dh", "urdf"]))
    doc = tomllib.loads(DH_STUDY if base == "dh" else URDF_STUDY)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
        if kind == "replace":
            parent[path[-1]] = draw(odd_values)
        elif kind == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(NAMES))] = draw(odd_values)
        else:
            parent.append(draw(odd_values))
    if not isinstance(doc.get("name", ""), (dict, list)) and draw(st.booleans()):
        doc["name"] = draw(st.sampled_from(NAMES))
    return base, doc


URDF_EDITS = [
    ('name="j2"', ['name="[/]j2"', 'name=""', 'name="j1"', 'name="$x$"', 'name="&lt;b&gt;"']),
    ('xyz="0.3 0 0"', ['xyz="0.3 0"', 'xyz="a b c"', 'xyz="nan 0 0"', 'xyz="1e400 0 0"', 'xyz=""']),
    ('lower="-1.5"', ['lower="x"', 'lower="2"', 'lower="inf"', 'lower=""']),
    ('type="revolute"', ['type="floating"', 'type=""', 'type="prismatic"', 'type="continuous"']),
    ('<child link="l2"/>', ['<child link="l1"/>', '<child link="base"/>', '<child/>', '']),
    ('<axis xyz="0 1 0"/>', ['<axis xyz="0 0 0"/>', '<axis xyz="0 1 0"/><mimic joint="j1"/>',
                             '<axis xyz="1e-300 0 0"/>']),
    ("</robot>", ["", '<joint name="j9" type="fixed"><parent link="tip"/><child link="x"/>'
                      "</joint></robot>", "<link/></robot>"]),
    ('<robot name="tiny">', ['<robot name="tiny">' + "<a>" * 50, "<robt>", '<robot name="[/]">']),
]  # fmt: skip


@st.composite
def mutated_urdf(draw):
    text = TINY_URDF
    for old, choices in draw(st.lists(st.sampled_from(URDF_EDITS), min_size=1, max_size=3)):
        text = text.replace(old, draw(st.sampled_from(choices)), 1)
    return text
