"""The arm's two-link planar kinematics (forward, Jacobian) and its mass matrix, the one copy every
Python tool uses.

Link lengths are the firmware's (firmware/arm/arm.c arm_params_default); joint angles
theta1 (joint 1) and theta3 (joint 3, relative to link 1), in rad.
"""
import math

ARM_L1, ARM_L2 = 0.50, 0.45     # m
# the rigid-body parameters of firmware/arm/arm.c arm_params_default: m kg, lc m, i kg m^2
ARM_PARAMS = dict(l1=ARM_L1, l2=ARM_L2, m1=7.0, lc1=0.20, i1=0.37, m2=3.5, lc2=0.30, i2=0.12)


def fk(t1, t3, m=math, l1=ARM_L1, l2=ARM_L2):
    """((elbow x, y), (end point x, y)) in m. m is the maths module: math for floats,
    numpy for arrays (element-wise); the end point is the elbow plus link 2."""
    ex, ey = l1 * m.cos(t1), l1 * m.sin(t1)
    return (ex, ey), (ex + l2 * m.cos(t1 + t3), ey + l2 * m.sin(t1 + t3))


def jacobian(t1, t3, m=math, l1=ARM_L1, l2=ARM_L2):
    """d(end point x, y)/d(theta1, theta3) as rows ((dx/dt1, dx/dt3), (dy/dt1, dy/dt3)), in m/rad;
    m as for fk (numpy: each entry an array of the shape of t1)."""
    s1, c1, s13, c13 = m.sin(t1), m.cos(t1), m.sin(t1 + t3), m.cos(t1 + t3)
    return ((-l1 * s1 - l2 * s13, -l2 * s13), (l1 * c1 + l2 * c13, l2 * c13))


def mass(t3, m=math, p=ARM_PARAMS):
    """The joint-space mass matrix ((M11, M12), (M12, M22)) in kg m^2 at elbow angle t3 (rad);
    m as for fk."""
    c3 = m.cos(t3)
    m22 = p["i2"] + p["m2"] * p["lc2"] ** 2
    h = p["m2"] * p["l1"] * p["lc2"]
    m11 = p["i1"] + m22 + p["m1"] * p["lc1"] ** 2 + p["m2"] * p["l1"] ** 2 + 2 * h * c3
    return ((m11, m22 + h * c3), (m22 + h * c3, m22))
