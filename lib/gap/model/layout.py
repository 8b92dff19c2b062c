"""The compiled model's packed arrays: their named indices, and the effect codes.

Read by :mod:`lib.gap.model._kernels` (imported by name) and by the readable API that packs the
arrays (:mod:`lib.gap.model.likelihood`, :mod:`lib.gap.model.design`, :mod:`lib.gap.inference.laplace`,
as ``layout.A_*``). Plain integer constants, so that numba compiles them in as literals.
"""

__all__ = [
    "W_RULE",
    "A_BRAKING",
    "A_D1",
    "A_D2",
    "A_M1",
    "A_M2",
    "A_MU_LOG_SD",
    "A_T_DOF",
    "A_T_LOG_BETA",
    "A_MU_MEASURED",
    "A_SURFACE",
    "A_USE1",
    "A_USE2",
    "EFFECT_CODES",
    "EFFECT_LOCKUP_DELAY",
    "EFFECT_MASS_RATIO_FACTOR",
    "EFFECT_NONE",
    "EFFECT_PRE_FRICTION_FACTOR",
    "EFFECT_RESTITUTION_SPEED",
    "EFFECT_SPEED_BIAS",
    "EFFECT_SPEED_FRICTION",
    "EFFECT_STRIKING_POST_FACTOR",
    "EFFECT_STRUCK_POST_FACTOR",
    "EFFECT_STRUCK_ROLLING",
    "G_GRAD",
    "G_VALUE",
    "GRAD_ALL",
    "GRAD_NONE",
    "GRAD_SHARED",
    "N_GRAD",
    "N_PARAMS",
    "N_ROW",
    "N_WORK",
    "P_E0",
    "P_MAGNITUDE",
    "P_MU_ICY",
    "P_MU_SNOWY",
    "P_SIGMA",
    "P_TAU",
    "W_D1",
    "W_D2",
    "W_DE0",
    "W_LI",
    "W_LOGW",
    "W_MU",
    "W_VI",
    "W_Z",
]

# Effect codes of the compiled model (the menu, then the probes of "where it lies").
EFFECT_NONE = 0
EFFECT_STRUCK_ROLLING = 1
EFFECT_LOCKUP_DELAY = 2
EFFECT_SPEED_FRICTION = 3
EFFECT_SPEED_BIAS = 4
EFFECT_RESTITUTION_SPEED = 5
EFFECT_PRE_FRICTION_FACTOR = 6
EFFECT_MASS_RATIO_FACTOR = 7
EFFECT_STRIKING_POST_FACTOR = 8
EFFECT_STRUCK_POST_FACTOR = 9
EFFECT_CODES = {
    "none": EFFECT_NONE,
    "struck_rolling": EFFECT_STRUCK_ROLLING,
    "lockup_delay": EFFECT_LOCKUP_DELAY,
    "speed_friction": EFFECT_SPEED_FRICTION,
    "speed_bias": EFFECT_SPEED_BIAS,
    "restitution_speed": EFFECT_RESTITUTION_SPEED,
    "pre_friction_factor": EFFECT_PRE_FRICTION_FACTOR,
    "mass_ratio_factor": EFFECT_MASS_RATIO_FACTOR,
    "striking_post_factor": EFFECT_STRIKING_POST_FACTOR,
    "struck_post_factor": EFFECT_STRUCK_POST_FACTOR,
}
"""Effect identifier -> code of the compiled model."""

# Model parameters: the shared parameters (in the order of lib.ranges.BASE), then the magnitude.
P_MU_ICY, P_MU_SNOWY, P_TAU, P_E0, P_SIGMA, P_MAGNITUDE = range(6)
N_PARAMS = 6

# One accident: surface (0 icy, 1 snowy), braking distance [m], masses [kg], recorded post-impact
# distances [m], whether each distance enters the likelihood (1.0) or is predicted (0.0), and a
# measured road friction (a test skid's) with the sd of its log (0: not measured), and the degrees
# of freedom of the recorded distances' Student-t errors (0: Gaussian errors) with the log of their
# normalising constant's beta function (computed once per table).
(
    A_SURFACE,
    A_BRAKING,
    A_M1,
    A_M2,
    A_D1,
    A_D2,
    A_USE1,
    A_USE2,
    A_MU_MEASURED,
    A_MU_LOG_SD,
    A_T_DOF,
    A_T_LOG_BETA,
) = range(12)
N_ROW = 12

# Quadrature workspace of one accident: log weight, both distances, impact speed, z, the log
# integrand itself, the friction, the integrand's slope in e0 and the rule's own log weight (the
# log weight less the log integrand), at each (speed node, t node).
W_LOGW, W_D1, W_D2, W_VI, W_Z, W_LI, W_MU, W_DE0, W_RULE = range(9)
N_WORK = 9

# Output of the likelihood kernel: the value, then the gradient in the P_* order.
G_VALUE = 0
G_GRAD = 1
N_GRAD = 1 + N_PARAMS

# What the likelihood kernel differentiates: nothing, the shared parameters, or also the magnitude.
GRAD_NONE = 0
GRAD_SHARED = 1
GRAD_ALL = 2
