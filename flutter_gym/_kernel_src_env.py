"""Kernel source of the environments, appended to the generated kernel module by
:mod:`flutter_gym.kernels` and formatted with the same fields as its core template
({N}, {STEP_LANE}, ...; literal braces doubled). Names available: N, NX, BLOCK, SENSOR,
math, np, njit, prange, maneuver, _acc, _jac_vec, rhs, and the analysis kernels.
"""

TEMPLATE = ""
