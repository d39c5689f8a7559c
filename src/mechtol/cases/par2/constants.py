"""PAR2's published constants (Brahmia et al. 2022), as printed, in one place; the SI forms
used by the case follow them."""

from __future__ import annotations

import numpy as np

# sec. 4: the nominal design D_i, La_i, Lb_i, d_i (m) of both branches, and the requirement
Y = np.array([0.275, 0.4, 0.6, 0.055] * 2)
ACCURACY = 10e-6  # m
MIN_TOL = 0.5e-6  # m, the minimum tolerance
LAMBDA = (0.5607, 7.4393)  # eigenvalues of the critical posture
FLOOR = 0.1021  # λ̂ of eq. 26
K1, K2 = 0.7, 0.03  # Brahmia-TB's reduction and eq. 26's coefficient
BRANCH_NAMES = ("D1", "La1", "Lb1", "d1", "D2", "La2", "Lb2", "d2")

# Table 1: D - d, La, Lb (m) and S_w (m²).  Sec. 3 states the bounds on (D - d, La, Lb) three
# times, differently: the multi-objective problem, the ε vector, the single-objective problem.
TABLE1 = ("0.440", "0.400", "0.600", "0.7477")
BOUNDS = {
    "single-objective problem": ((0.20, 0.70), (0.20, 0.60), (0.20, 1.00)),
    "multi-objective problem": ((0.07, 0.18), (0.20, 0.60), (0.20, 1.00)),
    "ε vector": ((0.07, 0.18), (0.20, 0.45), (0.20, 0.45)),
}
KAPPA_MAX = 5.0  # sec. 3: the κ_J filter of the workspace
ELBOW = (np.pi / 6, 11 * np.pi / 12)  # eq. 7: the elbow-angle limits (rad)

# Table 2 (µm), with the signs of sign(V)
TABLE2_SIGNED = np.array([-1.2507, -1.2606, 1.4611, 1.2535, 1.2549, 1.2426, -1.4611, -1.2563])
# Table 3 (µm): the first optimisation, then Lb1 and Lb2 reduced, then D1 and D2 reduced
TABLE3_FIRST = np.array(
    [1.250765609, 1.260668779, 1.46115230, 1.25357669, 1.2549431, 1.24262799, 1.461152396,
     1.256372776]
)  # fmt: skip
TABLE3_LB = np.array(
    [1.371879358, 1.409300567, 1.022807173, 1.398254927, 1.367378340, 1.293948264,
     1.022806135, 1.423541509]
)  # fmt: skip
TABLE3_D = np.array(
    [0.875535965, 1.394661933, 1.606111709, 1.375005988, 0.878460239, 1.365709043,
     1.606113004, 1.376351467]
)  # fmt: skip
PCT_LB = np.array([9.68, 11.78, -30, 11.54, 8.95, 4.13, -30, 13.3])  # Table 3 (%)
PCT_D = np.array([-30, 10.62, 9.92, 9.68, -30, 9.9, 9.92, 9.54])
DC_MEAN = ("3.729385284", "3.209646693", "4.105031894")  # Table 3: ΔC_mean (µm)

# the same boxes in SI units (m), unsigned
TABLE2_M = np.abs(TABLE2_SIGNED) * 1e-6
TABLE3_LB_M = TABLE3_LB * 1e-6
TABLE3_D_M = TABLE3_D * 1e-6
