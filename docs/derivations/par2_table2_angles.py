"""Recover the four angles behind Brahmia et al. (2022), Table 2 — numpy and scipy only.

Table 2 is Caro-TB on the eigenvalue-modified matrix Ŝ (eqs 26-29) of eq. 18 at the
"critical posture", which the paper does not give.  Eq. 18 depends on the posture only
through (q1, q2, ψ1, ψ2).  This script fits those four angles so that Caro-TB on Ŝ (printed
floor λ̂ = 0.1021, C = 10 µm, |u_i| ≥ 0.5 µm) reproduces Table 2, with a penalty keeping the
larger eigenvalue at the printed 7.4393.  Caro-TB is solved here from its definition
(max Σ log|u_i| on the ellipsoid uᵀŜu = C², u_i sign(V_i) ≥ 0), independently of mechtol.
"""

import numpy as np
from scipy.optimize import minimize

T2 = np.array([1.2507, 1.2606, 1.4611, 1.2535, 1.2549, 1.2426, 1.4611, 1.2563])  # µm
C, FLOOR, LO = 10.0, 0.1021, 0.5  # µm, -, µm


def jy(a):
    q1, q2, p1, p2 = a
    return np.array(
        [
            [1, np.cos(q1), -np.cos(p1), -1, -1, -np.cos(q2), np.cos(p2), 1],
            [0, -np.sin(q1), -np.sin(p1), 0, 0, -np.sin(q2), -np.sin(p2), 0],
        ]
    )


def caro_tb(a):
    J = jy(a)
    lam, P = np.linalg.eigh(J.T @ J)
    S = (P * np.maximum(lam, FLOOR)) @ P.T
    s = np.where(np.linalg.eigh(S)[1][:, -1] >= 0, 1.0, -1.0)
    best = None
    for y0 in (np.full(8, np.log(1.2)), np.full(8, np.log(0.9))):
        r = minimize(
            lambda y: -y.sum(), y0, method="SLSQP",
            bounds=[(np.log(LO), None)] * 8,
            constraints=[{"type": "eq", "fun": lambda y: (s * np.exp(y)) @ S @ (s * np.exp(y)) - C**2}],
            options={"ftol": 1e-14, "maxiter": 1000},
        )
        if r.success and (best is None or r.fun < best.fun):
            best = r
    return np.exp(best.x), np.linalg.eigvalsh(J @ J.T)


def misfit(a):
    try:
        u, lam = caro_tb(a)
    except Exception:
        return 1e3
    return np.sum((u - T2) ** 2) + 100 * (lam[-1] - 7.4393) ** 2


best = None
rng = np.random.default_rng(1)
for start in range(12):
    r = minimize(misfit, rng.uniform(0, 2 * np.pi, 4), method="Nelder-Mead",
                 options={"maxfev": 800, "xatol": 1e-8, "fatol": 1e-14})
    if best is None or r.fun < best.fun:
        best = r
r = minimize(misfit, best.x, method="Nelder-Mead", options={"maxfev": 3000, "xatol": 1e-9, "fatol": 1e-15})
a = np.mod(r.x, 2 * np.pi)
u, lam = caro_tb(a)
print("angles (rad):", np.array2string(a, precision=8))
print("angles (deg):", np.array2string(np.degrees(a), precision=2))
print("eigenvalues of J_y J_yᵀ:", np.array2string(lam, precision=5))
print("Caro-TB on Ŝ (µm):", np.array2string(u, precision=4))
print("Table 2      (µm):", np.array2string(T2, precision=4))
print("largest difference (µm): %.4f" % np.abs(u - T2).max())
