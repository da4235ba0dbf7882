"""The seed paper's closed-form platform terms, transcribed as printed -- for the errata
analysis in docs/reference.md and the self-check tests only.  The model does NOT use them.

Angles (alpha, beta, gamma) are the paper's; the inertia is diag(I_x, I_y, I_z) (eq. 32 with the
products of inertia dropped, as eq. 33 implicitly does).
"""
import numpy as np


def M_rot_eq33(beta, gamma, Ix, Iy, Iz):
    """Rotational 3x3 block (rows/cols alpha, beta, gamma) of eq. 31 with the entries of eq. 33."""
    cb, sb, cg, sg = np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    M44 = Ix * cb ** 2 * cg ** 2 + Iy * cb ** 2 * sg ** 2 + Iz * sb ** 2
    M45 = (Ix - Iy) * cb * cg * sg
    M46 = Iz * sb
    M55 = Ix * sg ** 2 + Iy * cg ** 2
    M66 = Iz
    return np.array([[M44, M45, M46],
                     [M45, M55, 0 * M55],
                     [M46, 0 * M55, M66 + 0 * M55]])


def M_eq31(m, beta, gamma, Ix, Iy, Iz):
    """Full 6x6 eq. 31 (translational block m I_3, no coupling)."""
    M = np.zeros((6, 6), dtype=np.result_type(beta, gamma, float))
    M[:3, :3] = m * np.eye(3)
    M[3:, 3:] = M_rot_eq33(beta, gamma, Ix, Iy, Iz)
    return M


def C22_eq35(beta, gamma, alpha_dot, beta_dot, gamma_dot, Ix, Iy, Iz):
    """Rotational block C22 of eq. 34, entries eq. 35 with k1..k5 of eqs. 36-40."""
    cb, sb, cg, sg = np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    k1 = cb * sb * (cg ** 2 * Ix + sg ** 2 * Iy - Iz)          # eq. 36
    k2 = cb ** 2 * cg * sg * (Ix - Iy)                          # eq. 37
    k3 = cg * sg ** 2 * (Ix - Iy)                               # eq. 38 (as printed)
    k4 = 0.5 * cb * (cg - sg) * (cg + sg) * (Ix - Iy)           # eq. 39
    k5 = cg * sg * (Ix - Iy)                                    # eq. 40
    a, b, g = alpha_dot, beta_dot, gamma_dot
    return np.array([[-k1 * b - k2 * g, -k1 * a - k3 * b + k4 * g, -k2 * a + k4 * b],
                     [k1 * a + k4 * g, k5 * g, k4 * a + k5 * b],
                     [k2 * a - k4 * b, -k4 * a - k5 * b, 0.0]])


def rotation_xyz(alpha, beta, gamma):
    """R = Rx(alpha) Ry(beta) Rz(gamma): the convention for which eq. 33 is the kinetic energy."""
    ca, sa, cb, sb, cg, sg = (np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta),
                              np.cos(gamma), np.sin(gamma))
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz
