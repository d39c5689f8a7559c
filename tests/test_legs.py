"""Platforms on generic legs (issue 28, point 2): each leg a serial chain ending at a spherical
platform joint.  A 6-UPS written leg by leg is the Gough–Stewart model; a 6-RUS (rotary
hexapod) against an own model (crank angles by an own closed-form inverse kinematics, the
platform by its own least-squares solve of the rods' distance equations); the study file,
its verbs and its refusals."""

from __future__ import annotations

import re
import textwrap

import numpy as np
import pytest
from scipy.optimize import least_squares

from mechtol import sensitivity, synthesize_tolerances, validate_box
from mechtol.cli import main
from mechtol.errors import InputError
from mechtol.kinematics.chains import Chain, DHRow, Origin
from mechtol.models.hexapod import gough_stewart, hexagon, rpy_matrices
from mechtol.models.legs import Leg, legged_platform, ups_leg
from mechtol.study import load_study
from mechtol.study.spec import SpecError

B_UPS, A_UPS = hexagon(0.5, 20), hexagon(0.3, 10)
POSES = np.array([[0, 0, 0.8, 0, 0, 0], [0.02, -0.01, 0.82, 0.03, -0.02, 0.05],
                  [-0.03, 0.02, 0.77, -0.04, 0.02, -0.06]])  # fmt: skip


def _ups_names(i: int) -> dict[str, str]:
    """The Gough–Stewart dimension -> its leg-by-leg name (the U's centre is the leg's base;
    the prismatic joint's offset d3 is the actuator's zero)."""
    out = {f"leg{i}.length": f"leg{i}.d3"}
    for ax in "xyz":
        out[f"base{i}.{ax}"] = f"leg{i}.base.{ax}"
        out[f"platform{i}.{ax}"] = f"platform{i}.{ax}"
    return out


def test_a_ups_platform_on_legs_is_the_gough_stewart_platform():
    legs = [ups_leg(B_UPS[i], A_UPS[i], A_UPS[i] + [0, 0, 0.8]) for i in range(6)]
    mech = legged_platform(legs, POSES, tool=[0, 0, 0.1])
    hexa = gough_stewart(B_UPS, A_UPS, POSES, tool=[0, 0, 0.1])
    names = [v.name for v in mech.variables]
    pairs = {k: v for i in range(1, 7) for k, v in _ups_names(i).items()}
    idx = [names.index(pairs[v.name]) for v in hexa.variables]
    Jl, Jh = sensitivity(mech).jacobians, sensitivity(hexa).jacobians
    assert Jl[:, :, idx] == pytest.approx(Jh, abs=1e-12)
    rng = np.random.default_rng(0)
    for size in (1e-6, 1e-4):
        dy = rng.uniform(-size, size, len(idx))
        yh = np.array([v.nominal for v in hexa.variables]) + dy
        yl = np.array([v.nominal for v in mech.variables])
        yl[idx] += dy
        assert mech.forward(yl)[:, :6] == pytest.approx(hexa.forward(yh), abs=1e-13)
    # the dimensions the hexapod model has not: a U offset moves the tool, a roll about the
    # leg's own axis does not
    assert np.abs(Jl[:, :, names.index("leg1.a1")]).max() > 0.1


# --------------------------------------------------------------- 6-RUS (rotary hexapod)
R_CRANK, ROD, TOOL = 0.1, 0.55, np.array([0.0, 0.0, 0.05])
B_RUS, A_RUS = hexagon(0.35, 12), hexagon(0.22, 18)
PSI = np.arctan2(B_RUS[:, 1], B_RUS[:, 0])
HOME = np.array([0, 0, 0.5, 0, 0, 0])
Q_RUS = np.array([HOME, [0.02, -0.01, 0.52, 0.03, -0.02, 0.05],
                  [-0.03, 0.02, 0.48, -0.04, 0.02, -0.06]])  # fmt: skip


def _frame(psi: float) -> np.ndarray:
    """The crank's frame Rz(ψ) Rx(90°): its axis horizontal and tangent, the crank turning
    in the vertical plane through the base joint."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, 0, -1],
                                                                     [0, 1, 0]])  # fmt: skip


def _crank(P, b, psi, r, rod):
    """Own inverse kinematics: the crank angle whose tip is ``rod`` from ``P`` (the upper
    of the two solutions)."""
    p = _frame(psi).T @ (P - b)
    K = (p @ p + r * r - rod * rod) / (2 * r)
    return np.arctan2(p[1], p[0]) + np.arccos(K / np.hypot(p[0], p[1]))


def _rus_legs() -> list[Leg]:
    out = []
    for i in range(6):
        rows = [DHRow(0.0, 0.0, R_CRANK, np.pi / 2), DHRow(0.0, 0.0, 0.0, np.pi / 2),
                DHRow(0.0, 0.0, 0.0, np.pi / 2)]  # fmt: skip
        chain = Chain.from_dh(rows, base=Origin(tuple(B_RUS[i]), (np.pi / 2, 0.0, PSI[i])),
                              tool=Origin((0.0, 0.0, ROD), (0.0, 0.0, 0.0)))  # fmt: skip
        th = _crank(HOME[:3] + A_RUS[i], B_RUS[i], PSI[i], R_CRANK, ROD)
        out.append(Leg(chain, tuple(A_RUS[i]), 0, (th, 0.0, 0.0)))  # U angles: from a gimbal
    return out


def _rotation(phi: np.ndarray) -> np.ndarray:
    t = np.linalg.norm(phi)
    if t == 0:
        return np.eye(3)
    k = phi / t
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def _own_error(q: np.ndarray, d: dict) -> np.ndarray:
    """The tool point's error of the RUS platform with deviations ``d``: the cranks at the
    nominal inverse kinematics (plus their zero errors), the platform where every rod has
    its length."""
    R0 = rpy_matrices(q[None])[0]
    P0 = q[:3] + A_RUS @ R0.T
    th = [_crank(P0[i], B_RUS[i], PSI[i], R_CRANK, ROD) + d["zero"][i] for i in range(6)]
    b, a, r, rod = B_RUS + d["b"], A_RUS + d["a"], R_CRANK + d["r"], ROD + d["rod"]
    tips = np.array([b[i] + _frame(PSI[i]) @ (r[i] * np.array([np.cos(th[i]), np.sin(th[i]),
                                                                0.0])) for i in range(6)])

    def rods(z):
        R = _rotation(z[3:]) @ R0
        return np.linalg.norm(z[:3] + a @ R.T - tips, axis=1) - rod

    z = least_squares(rods, np.r_[q[:3], 0, 0, 0], xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    return z[:3] + _rotation(z[3:]) @ R0 @ TOOL - (q[:3] + R0 @ TOOL)


def test_a_rus_platform_on_legs_against_an_own_model():
    mech = legged_platform(_rus_legs(), Q_RUS, tool=TOOL)
    th = mech.closure.postures(Q_RUS)
    for k, q in enumerate(Q_RUS):
        P = q[:3] + A_RUS @ rpy_matrices(q[None])[0].T
        own = [_crank(P[i], B_RUS[i], PSI[i], R_CRANK, ROD) for i in range(6)]
        assert np.angle(np.exp(1j * (th[k, :, 0] - own))) == pytest.approx(0, abs=1e-12)
    names = [v.name for v in mech.variables]
    rng = np.random.default_rng(2)
    for size in (1e-6, 2e-5):
        d = {key: rng.uniform(-size, size, shape) for key, shape in
             (("r", 6), ("rod", 6), ("zero", 6), ("b", (6, 3)), ("a", (6, 3)))}  # fmt: skip
        y = np.array([v.nominal for v in mech.variables])
        for i in range(6):
            for key, name in (("r", "a1"), ("rod", "tool.z"), ("zero", "theta1")):
                y[names.index(f"leg{i + 1}.{name}")] += d[key][i]
            for j, ax in enumerate("xyz"):
                y[names.index(f"leg{i + 1}.base.{ax}")] += d["b"][i, j]
                y[names.index(f"platform{i + 1}.{ax}")] += d["a"][i, j]
        own = np.array([_own_error(q, d) for q in Q_RUS])
        assert mech.forward(y)[:, :3] == pytest.approx(own, abs=1e-13)


def test_a_table_for_the_rus_platform_holds_in_the_own_model():
    vary = tuple(f"leg{i}.{n}" for i in range(1, 7) for n in ("a1", "tool.z", "theta1",
                                                                "base.x", "base.y", "base.z"))
    vary += tuple(f"platform{i}.{ax}" for i in range(1, 7) for ax in "xyz")
    mech = legged_platform(_rus_legs(), Q_RUS, tool=TOOL, vary=vary)
    box = synthesize_tolerances(mech, 20e-6, minimum=0.1e-6)
    check = validate_box(mech, box, 20e-6)
    assert box.status == "optimal" and check.linear.worst <= 1 + 1e-9
    assert check.worst_nonlinear < 1 + 1e-3  # second order: the cranks turn the rods
    t = np.array(box.tolerances)

    def deviations(dy: np.ndarray) -> dict:
        v = dict(zip(vary, dy))
        return {"r": np.array([v[f"leg{i}.a1"] for i in range(1, 7)]),
                "rod": np.array([v[f"leg{i}.tool.z"] for i in range(1, 7)]),
                "zero": np.array([v[f"leg{i}.theta1"] for i in range(1, 7)]),
                "b": np.array([[v[f"leg{i}.base.{ax}"] for ax in "xyz"] for i in range(1, 7)]),
                "a": np.array([[v[f"platform{i}.{ax}"] for ax in "xyz"] for i in range(1, 7)])}

    # adversarial corners in the own model: its own Jacobian (central differences) at each
    # pose, the corner sign(Jᵀu) of many directions u, the best of them solved in full
    rng = np.random.default_rng(5)
    worst = 0.0
    for q in Q_RUS:
        h = 1e-7
        J = np.column_stack([(_own_error(q, deviations(h * e)) - _own_error(q, deviations(-h * e)))
                             / (2 * h) for e in np.eye(len(vary))])  # fmt: skip
        u = rng.normal(size=(3, 4000))
        S = np.sign(J.T @ u).T * t
        best = S[np.argsort(np.linalg.norm(S @ J.T, axis=1))[-3:]]
        worst = max(worst, *(np.linalg.norm(_own_error(q, deviations(c))) for c in best))
    assert 20e-6 * (1 - 1e-3) < worst <= 20e-6 * check.worst_nonlinear * (1 + 1e-6)


def test_the_home_posture_chooses_the_assembly_mode():
    legs = _rus_legs()
    down = []
    for i, leg in enumerate(legs):  # the other crank solution: the lower one
        P = HOME[:3] + A_RUS[i]
        p = _frame(PSI[i]).T @ (P - B_RUS[i])
        K = (p @ p + R_CRANK**2 - ROD**2) / (2 * R_CRANK)
        th = np.arctan2(p[1], p[0]) - np.arccos(K / np.hypot(p[0], p[1]))
        down.append(Leg(leg.chain, leg.attach, 0, (th, 0.0, 0.0)))
    up = legged_platform(legs, Q_RUS, tool=TOOL).closure.postures(Q_RUS)
    low = legged_platform(down, Q_RUS, tool=TOOL).closure.postures(Q_RUS)
    assert np.abs(np.angle(np.exp(1j * (up[:, :, 0] - low[:, :, 0])))).min() > 0.1


def test_legs_are_checked():
    legs = [ups_leg(B_UPS[i], A_UPS[i], A_UPS[i] + [0, 0, 0.8]) for i in range(6)]
    with pytest.raises(InputError, match=r"has 6 legs .* got 5"):
        legged_platform(legs[:5], POSES)
    two = Chain.from_dh([DHRow(0.0, 0.0, 0.0, np.pi / 2), DHRow(0.0, 0.0, 0.0, 0.0,
                                                                 joint="prismatic")])
    with pytest.raises(InputError, match="leg 2 has 2 joints"):
        legged_platform([legs[0], Leg(two, (0, 0, 0), 1), *legs[2:]], POSES)
    # a RUS leg's rod is rigid: 3 m up is out of reach
    with pytest.raises(InputError, match="leg 1 cannot reach its platform joint at pose 2"):
        legged_platform(_rus_legs(), [HOME, [0, 0, 3.0, 0, 0, 0]])


# ------------------------------------------------------------------------- study file
def _ups_study(legs: int = 6) -> str:
    rows = []
    for i in range(legs):
        v = A_UPS[i] + [0, 0, 0.8] - B_UPS[i]
        t1 = np.degrees(np.arctan2(v[1], v[0]))
        t2 = np.degrees(np.arccos(-v[2] / np.linalg.norm(v)))
        rows.append(textwrap.dedent(f"""\
            [[mechanism.legs]]
            base = {{ xyz = [{float(B_UPS[i][0])!r}, {float(B_UPS[i][1])!r}, 0] }}
            dh = [{{ alpha = 90 }}, {{ alpha = 90 }}, {{ joint = "prismatic" }}]
            actuated = 3
            attach = [{float(A_UPS[i][0])!r}, {float(A_UPS[i][1])!r}, 0]
            joints = [{t1:.4f}, {t2:.4f}, {np.linalg.norm(v):.4f}]
            """))
    every = ", ".join(f'"{n}"' for i in range(1, 7) for n in _ups_names(i).values())
    poses = ", ".join(f"{{ xyz = {q[:3].tolist()}, rpy = {np.degrees(q[3:]).tolist()} }}"
                      for q in POSES)  # fmt: skip
    return textwrap.dedent("""\
        name = "UPS on legs"
        [mechanism]
        parallel = "legs"
        tool = { xyz = [0, 0, 0.1] }
        home = { xyz = [0, 0, 0.8] }
        """) + "".join(rows) + textwrap.dedent(f"""\
        [tolerances]
        vary = [{every}]
        minimum = "0.1 um"
        [poses]
        platform = [{poses}]
        [accuracy]
        bound = "20 um"
        """)


def _hexapod_study() -> str:
    poses = ", ".join(f"{{ xyz = {q[:3].tolist()}, rpy = {np.degrees(q[3:]).tolist()} }}"
                      for q in POSES)  # fmt: skip
    return textwrap.dedent(f"""\
        name = "hexapod"
        [mechanism]
        parallel = "gough-stewart"
        base_joints = {B_UPS.tolist()}
        platform_joints = {A_UPS.tolist()}
        tool = {{ xyz = [0, 0, 0.1] }}
        home = {{ xyz = [0, 0, 0.8] }}
        [tolerances]
        vary = ["*"]
        minimum = "0.1 um"
        [poses]
        platform = [{poses}]
        [accuracy]
        bound = "20 um"
        """)


def test_a_study_on_legs_issues_the_gough_stewart_table(tmp_path, capsys):
    legs, hexa = tmp_path / "legs.toml", tmp_path / "hexa.toml"
    legs.write_text(_ups_study())
    hexa.write_text(_hexapod_study())
    for path in (legs, hexa):
        assert main(["synthesize", str(path), "--output", str(path.with_suffix(".out.toml")),
                     "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    import tomllib

    t_legs = tomllib.loads(legs.with_suffix(".out.toml").read_text())["tolerances"]
    t_hexa = tomllib.loads(hexa.with_suffix(".out.toml").read_text())["tolerances"]
    pairs = {k: v for i in range(1, 7) for k, v in _ups_names(i).items()}
    assert {pairs[k]: v for k, v in t_hexa.items()} == t_legs
    out = legs.with_suffix(".out.toml")
    assert main(["validate", str(legs), "--tolerances", str(out)]) == 0
    assert main(["analyze", str(legs), "--json"]) == 0


def _nth(text: str, old: str, new: str, nth: int) -> str:
    """``text`` with the ``nth`` (0-based) occurrence of ``old`` replaced by ``new``."""
    at = -1
    for _ in range(nth + 1):
        at = text.index(old, at + 1)
    return text[:at] + new + text[at + len(old):]


def _line(text: str, needle: str, nth: int = 0) -> int:
    """The (1-based) line of the ``nth`` line of ``text`` that contains ``needle``."""
    return [n for n, line in enumerate(text.splitlines(), 1) if needle in line][nth]


def test_a_study_on_legs_refuses_what_it_cannot_do(tmp_path, capsys):
    path = tmp_path / "legs.toml"
    text = _ups_study()
    # the leg's own key, at its own line: the third leg's joints, its actuated
    third = _nth(text, "joints = [", "joints = [0, ", 2)
    path.write_text(third)
    with pytest.raises(SpecError, match=rf"legs\.toml:{_line(third, 'joints = [0, ')}: "
                                        r"mechanism\.legs\[2\]\.joints \(leg 3\): 4 values"):
        load_study(path)
    fourth = _nth(text, "actuated = 3", "actuated = 4", 3)
    path.write_text(fourth)
    with pytest.raises(SpecError, match=rf"legs\.toml:{_line(fourth, 'actuated = 4')}: "
                                        r"mechanism\.legs\[3\]\.actuated \(leg 4\): 4, but"):
        load_study(path)
    strict = text.replace("actuated = 3", 'actuated = "3"', 1)
    path.write_text(strict)
    with pytest.raises(SpecError, match=rf"legs\.toml:{_line(strict, 'actuated')}:"):
        load_study(path)
    two = text.replace('dh = [{ alpha = 90 }, { alpha = 90 }, { joint = "prismatic" }]',
                       'dh = [{ alpha = 90 }, { joint = "prismatic" }]', 1)  # fmt: skip
    path.write_text(two)
    with pytest.raises(SpecError, match=rf"legs\.toml:{_line(two, 'dh = ')}: "
                                        r"mechanism\.legs\[0\]\.dh \(leg 1\): 2 joints"):
        load_study(path)
    five = _ups_study(legs=5)
    path.write_text(five)
    with pytest.raises(SpecError, match=rf"legs\.toml:{_line(five, '[[mechanism.legs]]')}: "
                                        r"mechanism\.legs: a platform on legs has 6 legs"):
        load_study(path)
    path.write_text(text.replace('parallel = "legs"', 'parallel = "gough-stewart"'))
    with pytest.raises(SpecError, match="legs has no effect with parallel = 'gough-stewart'"):
        load_study(path)
    region = 'region = { ranges = [[-0.01, 0.01], [-0.01, 0.01], [0.79, 0.81], [-1, 1], ' \
             '[-1, 1], [-1, 1]], count = 8, seed = 1 }'  # fmt: skip
    start = text.index("platform = [")
    reg = text[:start] + region + text[text.index("\n", start):]
    path.write_text(reg)
    table = tmp_path / "t.toml"
    assert main(["synthesize", str(path), "--output", str(table)]) == 0
    out = capsys.readouterr().out
    assert "not certified over the region (a platform on legs, whose certification" in out
    assert "synthesize --certify runs it" in out  # certify itself: test_legs_certify.py


# --------------------------------------- 6-PSU: Liu, Chen & Gao (2022), CJME 35:34, Table 2
# nominal and identified a_i (platform joints), b_i (sliders' joints at q = 0), e_i (rails),
# l_i (rods), mm; the paper's machine, its table as printed
A_PSU = np.array([[24.465, 78.789, 0], [-24.465, 78.789, 0], [-80.466, -18.208, 0],
                  [-56.001, -60.582, 0], [56.001, -60.582, 0], [80.466, -18.208, 0]])
B_PSU = np.array([[188.527, 173.511, -178.076], [-188.527, 173.511, -178.076],
                  [-244.529, 76.514, -178.076], [-56.002, -250.025, -178.076],
                  [56.002, -250.025, -178.076], [244.529, 76.514, -178.076]])
A_ID = np.array([[25.197, 78.966, 0.150], [-24.621, 79.072, 0.135], [-81.139, -17.717, -0.166],
                 [-56.157, -61.042, -0.029], [55.878, -61.432, -0.056],
                 [80.866, -18.312, 0.122]])  # fmt: skip
B_ID = np.array([[187.018, 172.224, -180.401], [-186.919, 173.674, -181.408],
                 [-242.195, 76.437, -181.098], [-56.800, -248.027, -181.689],
                 [55.208, -247.940, -181.469], [243.099, 75.538, -181.038]])  # fmt: skip
E_ID = np.array([[0.0009, -0.0022, 1], [0.0002, -0.0006, 1], [0.0014, 0.0015, 1],
                 [-0.0016, 0.0002, 1], [0.0027, 0.0010, 1], [0.0000, -0.0003, 1]])
L_ID = np.array([260.137, 261.328, 259.951, 260.309, 259.796, 260.876])


def _sliders(q: np.ndarray, a, b, e, ell) -> np.ndarray:
    """Each slider's travel along its rail where its rod reaches the platform joint (the
    slider below it): ``‖P − b − s e‖ = l`` solved for ``s``, in closed form."""
    P = q[:3] + a @ rpy_matrices(q[None])[0].T
    d = P - b
    along = np.sum(d * e, axis=1)
    return along - np.sqrt(along**2 - np.sum(d * d, axis=1) + ell**2)


def _own_psu_error(q, tool, s, a, b, e, ell) -> np.ndarray:
    """The tool point's error of a 6-PSU whose sliders are at ``s``: the platform where every
    rod has its length, by least squares on the six distance equations."""
    R0 = rpy_matrices(q[None])[0]

    def rods(z):
        R = _rotation(z[3:]) @ R0
        return np.linalg.norm(z[:3] + a @ R.T - b - s[:, None] * e, axis=1) - ell

    z = least_squares(rods, np.r_[q[:3], 0, 0, 0], xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    return z[:3] + _rotation(z[3:]) @ R0 @ tool - (q[:3] + R0 @ tool)


def test_the_psu_example_is_the_papers_machine():
    """examples/psu-hexapod.toml is Table 2's nominal machine: its home pose has every slider
    at q = 0 (to the table's rounding), the study's sliders are the closed-form inverse
    kinematics, and the machine as identified (Table 2's other column, e_i normalised) has
    the tool errors of the own model above: the study's full model holds for deviations of
    millimetres, not only for tolerances."""
    from pathlib import Path

    st = load_study(Path(__file__).resolve().parents[1] / "examples" / "psu-hexapod.toml")
    mech = st.mechanism
    Q = mech.poses.values
    a, b, z = A_PSU / 1e3, B_PSU / 1e3, np.array([0.0, 0, 1])
    e, ell = np.tile(z, (6, 1)), np.full(6, 0.26)
    own = np.array([_sliders(q, a, b, e, ell) for q in Q])
    th = mech.closure.postures(Q)
    assert np.abs(th[:, :, 0] - own).max() < 1e-12
    assert np.abs(own[0]).max() < 1e-6  # home: every slider at 0 (the table's µm digits)
    names = [v.name for v in mech.variables]
    y = np.array([v.nominal for v in mech.variables])
    E = E_ID / np.linalg.norm(E_ID, axis=1)[:, None]
    for i in range(6):  # e = Rz(0) Ry(pitch) Rx(roll) z = (sin p cos r, −sin r, cos p cos r)
        for j, ax in enumerate("xyz"):
            y[names.index(f"platform{i + 1}.{ax}")] = A_ID[i, j] / 1e3
            y[names.index(f"leg{i + 1}.base.{ax}")] = B_ID[i, j] / 1e3
        y[names.index(f"leg{i + 1}.base.roll")] = -np.arcsin(E[i, 1])
        y[names.index(f"leg{i + 1}.base.pitch")] = np.arctan2(E[i, 0], E[i, 2])
        y[names.index(f"leg{i + 1}.tool.z")] = L_ID[i] / 1e3
    tool = np.array([0, 0, 0.1])
    ref = np.array([_own_psu_error(q, tool, own[k], A_ID / 1e3, B_ID / 1e3, E, L_ID / 1e3)
                    for k, q in enumerate(Q)])  # fmt: skip
    got = mech.forward(y)[:, :3]
    assert np.abs(ref).max() > 1e-3  # millimetres: the machine before its calibration
    assert got == pytest.approx(ref, abs=1e-12)


def test_a_sweep_of_legs_is_the_study_written_with_its_values(tmp_path):
    """A [sweep] of a platform on legs (the rods of every leg, the bases' radius) gives each
    design the table of the study file written with those values: the legs' chains and
    origins through the file's own parser, not the sweep's."""
    from pathlib import Path

    from mechtol.study.sweep import study_sweep
    from mechtol.study.workflow import synthesize as synthesize_study

    text = (Path(__file__).resolve().parents[1] / "examples" / "rotary-hexapod.toml").read_text()
    path = tmp_path / "rus.toml"
    path.write_text(text + '\n[sweep]\nparameters = { "leg*.tool.z" = [0.54, 0.56], '
                    'base_radius = [0.44, 0.46], "leg2.alpha1" = [89, 91] }\ncount = 2\n')
    res = study_sweep(load_study(path), workers=1)
    # both designs: the first one stalled Clarabel with its default equilibration
    assert len(res.designs) == 2 and np.all(np.isfinite(res.log_volume))
    rod, radius, alpha = (float(v) for v in res.designs[0])
    assert 0.54 <= rod <= 0.56 and np.deg2rad(89) <= alpha <= np.deg2rad(91)  # SI inside
    alpha = float(np.rad2deg(alpha))
    own = text.replace("tool = { xyz = [0, 0, 0.55] }", f"tool = {{ xyz = [0, 0, {rod!r}] }}")
    s = radius / 0.45  # the bases' largest distance from the axis: 0.45 m
    own, n = re.subn(r"base = \{ xyz = \[([-0-9.]+), ([-0-9.]+), 0\]",
                     lambda g: f"base = {{ xyz = [{float(g[1]) * s!r}, {float(g[2]) * s!r}, 0]",
                     own)  # fmt: skip
    assert n == 6
    second = own.index("[[mechanism.legs]]", own.index("[[mechanism.legs]]") + 1)
    own = own[:second] + own[second:].replace("{ a = 0.1, alpha = 90 }",
                                              f"{{ a = 0.1, alpha = {alpha!r} }}", 1)
    assert own.count(f"0, {rod!r}]") == 6 and own.count(f"alpha = {alpha!r}") == 1
    (tmp_path / "own.toml").write_text(own)
    box = synthesize_study(load_study(tmp_path / "own.toml")).box
    assert res.log_volume[0] == pytest.approx(np.sum(np.log10(2 * box.tolerances)), abs=1e-9)
    path.write_text(text + '\n[sweep]\nparameters = { "leg7.a1" = [0.09, 0.11] }\ngrid = 2\n')
    with pytest.raises(SpecError, match=r"rus\.toml:\d+: sweep.parameters: 'leg7.a1' is not a "
                                        r"size .* a parameter of the legs' chains"):
        study_sweep(load_study(path), workers=1)


@pytest.mark.parametrize(("keys", "clash"), [
    ('"leg1.a1" = [0.09, 0.11], "leg*.a1" = [0.09, 0.11]', "'leg1.a1' and 'leg\\*.a1' both "
                                                            "set leg 1's a1"),
    ('base_radius = [0.4, 0.5], "leg2.base.y" = [0.1, 0.2]', "'base_radius' and 'leg2.base.y' "
                                                             "both set leg 2's base.y"),
])  # fmt: skip
def test_a_sweep_refuses_two_keys_that_set_one_value(tmp_path, keys, clash):
    """Two swept names that set one value of a leg (a leg's own and every leg's, a radius and
    a base coordinate): refused at the [sweep] table, not one silently overriding the other."""
    from pathlib import Path

    from mechtol.study.sweep import study_sweep

    text = (Path(__file__).resolve().parents[1] / "examples" / "rotary-hexapod.toml").read_text()
    path = tmp_path / "rus.toml"
    path.write_text(text + f"\n[sweep]\nparameters = {{ {keys} }}\ngrid = 2\n")
    with pytest.raises(SpecError, match=rf"rus\.toml:\d+: sweep.parameters: {clash}"):
        study_sweep(load_study(path), workers=1)
