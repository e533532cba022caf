#!/usr/bin/env python3
"""Numbers behind docs/arm.md: the default arm model of firmware/arm/arm.c
(planar serial 2R, theta1 absolute, theta3 relative, no gravity) evaluated at
a few configurations.  Run:  .venv/bin/python tools/arm_numbers.py [--kp a,b --kv a,b]

Printed per configuration: end-point position, det J, effective end-point mass
(J M^-1 J^T)^-1 eigenvalues, end-point stiffness J^-T Kp J^-1 eigenvalues,
sigma_min / sigma_max of J Kp^-1 J^T (the eq. (39) bound), end-point servo
damping J^-T Kv J^-1 eigenvalues, the end-point modes (stiffness, mass,
damping along the stiff direction) and the end-point acceleration that the
torque limits guarantee in every direction (from rest).
Then the joint-space modes: natural frequencies and damping ratios (diagonal
approximation and the coupled generalized eigenproblem).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hctools import kin  # noqa: E402  (the one copy of the arm's kinematics and masses)
from hctools.kin import fk as _fk  # noqa: E402

P = kin.ARM_PARAMS
G0 = 9.80665


def mass(th3, p=P):
    return np.array(kin.mass(th3, np, p))


def jac(th1, th3, p=P):
    return np.array(kin.jacobian(th1, th3, np, p["l1"], p["l2"]))


def fk(th1, th3, p=P):
    return np.array(_fk(th1, th3, np, p["l1"], p["l2"])[1])


def guaranteed_accel(J, M, tau_max):
    """Radius of the largest disc inside the parallelogram J M^-1 [-tmax, tmax]^2:
    the end-point acceleration available in EVERY direction from rest."""
    A = J @ np.linalg.inv(M) @ np.diag(tau_max)   # columns: accel per unit-box edge
    # parallelogram {A u : |u_i| <= 1}; distance from 0 to the edge u_i = 1 is
    # 1 / |row i of A^-1|
    Ainv = np.linalg.inv(A)
    return min(1.0 / np.linalg.norm(Ainv[i]) for i in range(2))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kp", default="400,200")
    ap.add_argument("--kv", default="40,15")
    ap.add_argument("--tau-max", default="150,50")
    a = ap.parse_args()
    kp = np.array([float(v) for v in a.kp.split(",")])
    kv = np.array([float(v) for v in a.kv.split(",")])
    tmax = np.array([float(v) for v in a.tau_max.split(",")])
    Kp, Kv = np.diag(kp), np.diag(kv)
    print(f"Kp = {kp} N m/rad, Kv = {kv} N m s/rad, tau_max = {tmax} N m")
    print()
    hdr = ("th1  th3  | x     y     r    | detJ   | m_eff kg    | K_x N/m       |"
           " sig_min  sig_max m/N | B_x N s/m    | stiff dir: k   m   b   zeta | a_min g")
    print(hdr)
    for th1d, th3d in [(0, 30), (0, 45), (0, 60), (0, 75), (0, 90), (0, 105), (0, 120),
                       (0, 135), (0, 150), (0, 10)]:
        th1, th3 = np.radians(th1d), np.radians(th3d)
        J, M = jac(th1, th3), mass(th3)
        Ji = np.linalg.inv(J)
        Lam = np.linalg.inv(J @ np.linalg.inv(M) @ J.T)
        Kx = Ji.T @ Kp @ Ji
        Bx = Ji.T @ Kv @ Ji
        S = J @ np.linalg.inv(Kp) @ J.T
        sv = np.linalg.svd(S, compute_uv=False)
        # stiff direction: eigenvector of K_x with the largest eigenvalue
        w, V = np.linalg.eigh(Kx)
        n = V[:, 1]
        k_n, m_n, b_n = n @ Kx @ n, 1.0 / (n @ np.linalg.inv(Lam) @ n), n @ Bx @ n
        zeta = b_n / (2 * np.sqrt(k_n * m_n))
        x, y = fk(th1, th3)
        print(f"{th1d:3d} {th3d:4d}  | {x:5.3f} {y:5.3f} {np.hypot(x, y):4.2f} | "
              f"{np.linalg.det(J):6.4f} | {np.linalg.eigvalsh(Lam)[0]:5.2f} {np.linalg.eigvalsh(Lam)[1]:6.2f} | "
              f"{w[0]:6.0f} {w[1]:7.0f} | {sv[-1]:.2e} {sv[0]:.2e} | "
              f"{np.linalg.eigvalsh(Bx)[0]:5.1f} {np.linalg.eigvalsh(Bx)[1]:6.1f} | "
              f"{k_n:6.0f} {m_n:4.1f} {b_n:5.1f} {zeta:4.2f} | "
              f"{guaranteed_accel(J, M, tmax) / G0:5.2f}")
    print()
    print("joint modes (diagonal approx.: w_i = sqrt(Kp_i/M_ii), zeta_i = Kv_i/(2 sqrt(Kp_i M_ii)));"
          " coupled: eig(M^-1 Kp) with the modal damping ratio")
    for th3d in [0, 45, 90, 135, 180]:
        M = mass(np.radians(th3d))
        wd = np.sqrt(kp / np.diag(M))
        zd = kv / (2 * np.sqrt(kp * np.diag(M)))
        lam, V = np.linalg.eig(np.linalg.solve(M, Kp))
        idx = np.argsort(lam.real)
        lam, V = lam.real[idx], V.real[:, idx]
        zc = []
        for i in range(2):
            v = V[:, i]
            zc.append((v @ Kv @ v) / (2 * np.sqrt((v @ Kp @ v) * (v @ M @ v))))
        print(f"th3 {th3d:3d} deg: M = [{M[0,0]:.3f} {M[0,1]:.3f}; {M[1,1]:.3f}] kg m^2 | "
              f"diag: f = {wd[0]/2/np.pi:.2f}, {wd[1]/2/np.pi:.2f} Hz, zeta = {zd[0]:.2f}, {zd[1]:.2f} | "
              f"coupled: f = {np.sqrt(lam[0])/2/np.pi:.2f}, {np.sqrt(lam[1])/2/np.pi:.2f} Hz, "
              f"zeta = {zc[0]:.2f}, {zc[1]:.2f}")
    # discrete-time check of the 1 kHz PD servo (ZOH) on the decoupled joints:
    # poles of the sampled double integrator with PD on sampled state
    print()
    dt = 1e-3
    for th3d in [0, 90, 180]:
        M = mass(np.radians(th3d))
        for i in range(2):
            m = M[i, i]
            Ad = np.array([[1, dt], [0, 1]])
            Bd = np.array([[dt * dt / 2 / m], [dt / m]])
            K = np.array([[kp[i], kv[i]]])
            rho = max(abs(np.linalg.eigvals(Ad - Bd @ K)))
            print(f"th3 {th3d:3d} joint {i + 1}: discrete PD closed-loop spectral radius {rho:.5f}")
    # the wall-normal 1-DOF model of docs/arm.md §7 at the stiff direction of theta3 = 105 deg
    th3 = np.radians(105)
    J, M = jac(0, th3), mass(th3)
    Ji = np.linalg.inv(J)
    Kx, Bx = Ji.T @ Kp @ Ji, Ji.T @ Kv @ Ji
    w, V = np.linalg.eigh(Kx)
    n = V[:, 1]
    k_n, b_n = n @ Kx @ n, n @ Bx @ n
    m_n = 1.0 / (n @ J @ np.linalg.inv(M) @ J.T @ n)
    T = 0.05
    print()
    print(f"wall-normal 1-DOF model at theta3 = 105 deg: k = {k_n:.0f} N/m, m = {m_n:.2f} kg, "
          f"b = {b_n:.0f} N s/m, H = H0/({T} s + 1), 1 kHz ZOH, wall ke, r = 4 mm beyond the wall")
    print(f"  eq. (39) bound 1/k = {1 / k_n:.2e} m/N; contact-resonance estimate of the real "
          f"threshold b T / (k m) = {b_n * T / (k_n * m_n):.2e} m/N")
    for ke in [5e4, 2e5, 1e6]:
        row = []
        for H0 in [3e-4, 5e-4, 9e-4, 1.5e-3]:
            mean, pp = wall_1dof(H0, k_n, b_n, m_n, ke, T)
            row.append(f"H0 {H0:.4f}: {mean:5.2f} N p-p {pp:7.3f}")
        print(f"  ke {ke:.0e} N/m | " + " | ".join(row))


def wall_1dof(H0, k, b, m, ke, T, P=1e-3, r=0.004, dur=3.0, sub=50):
    """Mean normal force and its peak-to-peak over the last 0.5 s. The arm is a
    mass m on the servo spring k / damper b (PD at the sample rate, ZOH), the
    command is r - H(f) with H discretised by ZOH, the wall a unilateral spring."""
    a = np.exp(-P / T)
    x, v, y, dt = -0.002, 0.0, 0.0, P / sub
    fs = []
    for _ in range(int(dur / P)):
        u = k * (r - y - x) - b * v
        for _ in range(sub):
            fw = ke * x if x > 0 else 0.0
            v += (u - fw) / m * dt
            x += v * dt
        f = ke * x if x > 0 else 0.0
        y = a * y + (1 - a) * H0 * f
        fs.append(f)
    tail = np.array(fs[-500:])
    return tail.mean(), tail.max() - tail.min()


if __name__ == "__main__":
    main()
