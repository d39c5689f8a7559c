"""A chain's tip written entry by entry: for any values numpy's ufuncs take (floats, arrays,
and the balls of :mod:`mechtol.certification.balls`, over which ``certify`` encloses a
platform on legs).

:meth:`~mechtol.Chain.forward` multiplies stacked arrays; an enclosure of its result needs
the same transforms as sums and products of single entries, which is what :func:`chain_tip`
computes: the frame's three columns and its origin as lists of three entries, each
elementary transform applied as :meth:`~mechtol.Chain.forward` applies it.  The constants
0 and 1 of the base frame stay Python floats until a value multiplies them, so that a
transform of the fixed base costs nothing.

Examples
--------
>>> import numpy as np
>>> from mechtol import Chain
>>> from mechtol.kinematics.chains import DHRow
>>> arm = Chain.from_dh([DHRow(a=0.4), DHRow(a=0.3, alpha=0.2)])
>>> q = np.array([[0.3, -0.5], [1.0, 0.2]])
>>> tip = chain_tip(arm, [q[:, 0], q[:, 1]], arm.values)
>>> tip[2]  # the plane's z: never moved, still the constant
0.0
>>> bool(np.allclose(np.stack(tip[:2], axis=1), arm.forward(q)[:, :2], rtol=0, atol=1e-15))
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .chains import _AXIS_INDEX, Chain

__all__ = ["chain_columns", "chain_sweep", "chain_tip"]


def _zero(a) -> bool:
    return isinstance(a, float) and a == 0.0


def _times(a, b):
    """``a b``, exact for the float constants 0 and 1."""
    if _zero(a) or _zero(b):
        return 0.0
    if isinstance(a, float) and a == 1.0:
        return b
    if isinstance(b, float) and b == 1.0:
        return a
    return a * b


def _plus(a, b):
    return b if _zero(a) else a if _zero(b) else a + b


def _dot(u: Sequence, v: Sequence):
    out = 0.0
    for a, b in zip(u, v):
        out = _plus(out, _times(a, b))
    return out


def _rodrigues(axis, c, s) -> list[list]:
    """The rotation by the angle of cosine ``c``, sine ``s`` about the unit ``axis``,
    entry ``[n][m]``."""
    x, y, z = (float(v) for v in axis)
    C = 1 - c
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]  # fmt: skip


def chain_tip(chain: Chain, joints: Sequence, values: Mapping[str, object]) -> list:
    """The tip of ``chain`` as three entries (x, y, z in its base frame).

    Parameters
    ----------
    chain : Chain
        The chain whose transforms are applied.
    joints : sequence
        One value (float, array or ball) per joint variable.
    values : mapping
        Every parameter of the chain by name (floats, arrays or balls).

    Returns
    -------
    list
        ``[x, y, z]``, each of the type the arithmetic of the inputs gives (the float 0.0
        for a coordinate no transform moves).
    """
    return chain_sweep(chain, joints, values, record=False)[0]


def chain_sweep(chain: Chain, joints: Sequence, values: Mapping[str, object],
                record: bool = True) -> tuple[list, list, list]:  # fmt: skip
    """The tip (three entries), and with ``record`` each transform's axis in the base frame
    and the origin of the frame it acts in (lists of three entries per transform), for
    :func:`chain_columns`; see :func:`chain_tip`."""
    cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]  # cols[c][r] = R[r, c]
    o = [0.0, 0.0, 0.0]
    axes, origins = [], []
    for t in chain.transforms:
        v = 0.0 if t.parameter is None else values[t.parameter]
        if t.joint is not None:
            v = _plus(v, _times(t.gear, joints[t.joint]))
        c = _AXIS_INDEX.get(t.axis)
        if record or (t.kind == "T" and not _zero(v)):
            u = cols[c] if c is not None else [_dot([cols[n][r] for n in range(3)], t.axis)
                                               for r in range(3)]  # fmt: skip
        if record:
            axes.append(u)
            origins.append(o)
        if _zero(v):  # a fixed transform of value 0: the identity
            continue
        if t.kind == "T":
            o = [_plus(o[r], _times(v, u[r])) for r in range(3)]
            continue
        cs, sn = np.cos(v), np.sin(v)
        if c is not None:
            i, j = (c + 1) % 3, (c + 2) % 3
            cols[i], cols[j] = (
                [_plus(_times(cs, a), _times(sn, b)) for a, b in zip(cols[i], cols[j])],
                [_plus(_times(cs, b), -_times(sn, a)) for a, b in zip(cols[i], cols[j])])
        else:
            rot = _rodrigues(t.axis, cs, sn)
            cols = [[_dot([cols[n][r] for n in range(3)], [rot[n][m] for n in range(3)])
                     for r in range(3)] for m in range(3)]  # fmt: skip
    return o, axes, origins


def chain_columns(chain: Chain, sweep: tuple, select: Sequence[int],
                  geared: bool = False) -> list:  # fmt: skip
    """The tip's derivative by the value of the transforms ``select`` together (a
    parameter's, or with ``geared`` a joint variable's, each transform times its gear):
    ``u`` for a translation, ``u × (E − o)`` for a rotation, as
    :meth:`~mechtol.Chain.parameter_jacobian` takes it, entry by entry."""
    tip, axes, origins = sweep
    d: list = [0.0, 0.0, 0.0]
    for i in select:
        t, u = chain.transforms[i], axes[i]
        if t.kind == "T":
            term = u
        else:
            e = [_plus(tip[r], -origins[i][r]) for r in range(3)]
            term = [_plus(_times(u[1], e[2]), -_times(u[2], e[1])),
                    _plus(_times(u[2], e[0]), -_times(u[0], e[2])),
                    _plus(_times(u[0], e[1]), -_times(u[1], e[0]))]  # fmt: skip
        g = t.gear if geared else 1.0
        d = [_plus(d[r], _times(g, term[r])) for r in range(3)]
    return d


def chain_deviation(chain: Chain, joints: Sequence, deviations: Sequence,
                    changed: Mapping[str, object]) -> list:  # fmt: skip
    """The tip's deviation ``F(q + δq, p + δp) − F(q, p)`` (three entries), ``p`` the
    chain's own values, ``δq`` the joints' ``deviations`` and ``δp`` the parameters'
    (``changed``, by name; the others 0), written so that every term carries a deviation:
    ``cos(v + δ) − cos v = −2 sin(v + δ/2) sin(δ/2)`` (and the sine's), the frame and its
    deviation carried side by side.  Over enclosures the wide ranges of ``q`` then enter
    only multiplied by the small deviations (the difference of two tips would wrap them
    twice); the same value on floats, to rounding."""
    cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    dcols = [[0.0, 0.0, 0.0] for _ in range(3)]
    o, do = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    for t in chain.transforms:
        v = 0.0 if t.parameter is None else chain.values[t.parameter]
        dv = 0.0 if t.parameter is None else changed.get(t.parameter, 0.0)
        if t.joint is not None:
            v = _plus(v, _times(t.gear, joints[t.joint]))
            dv = _plus(dv, _times(t.gear, deviations[t.joint]))
        if _zero(v) and _zero(dv):
            continue
        c = _AXIS_INDEX.get(t.axis)
        if t.kind == "T":
            u, du = ((cols[c], dcols[c]) if c is not None else
                     ([_dot([m[r] for m in cols], t.axis) for r in range(3)],
                      [_dot([m[r] for m in dcols], t.axis) for r in range(3)]))  # fmt: skip
            do = [_plus(do[r], _plus(_times(v, du[r]), _times(dv, _plus(u[r], du[r]))))
                  for r in range(3)]  # fmt: skip
            o = [_plus(o[r], _times(v, u[r])) for r in range(3)]
            continue
        cs, sn = np.cos(v), np.sin(v)
        dc, ds = 0.0, 0.0
        if not _zero(dv):
            half, s2 = v + dv * 0.5, np.sin(dv * 0.5)
            dc, ds = -2.0 * np.sin(half) * s2, 2.0 * np.cos(half) * s2
        cols, dcols = _turn(t.axis, c, (cols, dcols), (cs, sn, dc, ds))
    return do


def _turn(axis, c, frame: tuple, trig: tuple) -> tuple[list, list]:
    """The frame's columns and their deviations after a rotation about ``axis`` (``c``:
    its coordinate, or None) of cosine and sine ``cs, sn`` and their deviations ``dc, ds``:
    ``R' = R Rot``, ``ΔR' = ΔR (Rot + ΔRot) + R ΔRot``."""
    (cols, dcols), (cs, sn, dc, ds) = frame, trig
    full_c, full_s = _plus(cs, dc), _plus(sn, ds)
    if c is not None:
        i, j = (c + 1) % 3, (c + 2) % 3
        ci, cj, di, dj = cols[i], cols[j], dcols[i], dcols[j]
        new, dnew = [list(m) for m in cols], [list(m) for m in dcols]
        for r in range(3):
            new[i][r] = _plus(_times(cs, ci[r]), _times(sn, cj[r]))
            new[j][r] = _plus(_times(cs, cj[r]), -_times(sn, ci[r]))
            dnew[i][r] = _plus(_plus(_times(di[r], full_c), _times(ci[r], dc)),
                               _plus(_times(dj[r], full_s), _times(cj[r], ds)))
            dnew[j][r] = _plus(_plus(_times(dj[r], full_c), _times(cj[r], dc)),
                               -_plus(_times(di[r], full_s), _times(ci[r], ds)))
        return new, dnew
    rot = _rodrigues(axis, cs, sn)
    a = [float(x) for x in axis]
    skew = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
    drot = [[_plus(_times(dc, (1.0 if n == m else 0.0) - a[n] * a[m]), _times(ds, skew[n][m]))
             for m in range(3)] for n in range(3)]  # fmt: skip
    full = [[_plus(rot[n][m], drot[n][m]) for m in range(3)] for n in range(3)]

    def times(A, B):  # columns A (A[n][r] = matrix[r, n]) times the matrix B[n][m]
        return [[_dot([A[n][r] for n in range(3)], [B[n][m] for n in range(3)])
                 for r in range(3)] for m in range(3)]  # fmt: skip

    dnew = times(dcols, full)
    turned = times(cols, drot)
    return times(cols, rot), [[_plus(dnew[m][r], turned[m][r]) for r in range(3)]
                              for m in range(3)]  # fmt: skip
