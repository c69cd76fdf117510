#!/usr/bin/env python3
"""Write cases/andrews-squeezer.toml: Andrews' squeezing mechanism in natural coordinates.

The mechanism is the seven-body planar loop of Hairer & Wanner, Solving Ordinary
Differential Equations II (2nd ed., 1996), section VII.7, with the data and the
consistent initial angles of the CWI / Bari test set for IVP solvers (problem
"andrews", Mazzia & Magherini). This script places the bodies in the plane z = 0 at the
initial angles and writes them as a `[system]` case, so the published numbers stay the
one source of the geometry. Usage: python3 tools/andrews_squeezer.py > cases/andrews-squeezer.toml

Bodies (Hairer & Wanner's numbering and angles):
  1 crank    O-F, angle beta about the fixed point O, driven by the torque mom
  2 coupler  F-E, angle beta + Theta
  3 rocker   B-E about the fixed point B, angle gamma; the spring from its point D to C
  4, 5       E-P45 (angle Phi + delta) and A-P45 (angle delta about the fixed point A)
  6, 7       E-P67 (angle Omega + epsilon) and A-P67 (angle epsilon about A)

In three dimensions a planar loop of revolute joints repeats three constraints per loop
(out-of-plane translation and tilts). Each of the three loops therefore has one
spherical joint and one universal joint in place of two revolutes (5 + 3 + 4 + 5 rows
for the four-bar O-F-E-B, 5 + 3 + 4 for each dyad at A): 41 independent rows for 42
coordinates of motion. The universal joint's axes (the plane's normal on one body, the
in-plane normal to the link on the other) lock the link's spin about its own line, so
the mechanism keeps one degree of freedom and stays in its plane.
"""
from math import cos, sin, sqrt

# Data of the test set (SI units).
M = [0.04325, 0.00365, 0.02373, 0.00706, 0.07050, 0.00706, 0.05498]
I = [2.194e-6, 4.410e-7, 5.255e-6, 5.667e-7, 1.169e-5, 5.667e-7, 1.912e-5]
XA, YA = -0.06934, -0.00227
XB, YB = -0.03635, 0.03273
XC, YC = 0.014, 0.072
D, DA, E, EA = 28e-3, 115e-4, 2e-2, 1421e-5
RR, RA = 7e-3, 92e-5
SS, SA, SB, SC, SD = 35e-3, 1874e-5, 1043e-5, 18e-3, 2e-2
TA, TB = 2308e-5, 916e-5
U, UA, UB = 4e-2, 1228e-5, 449e-5
ZF, ZT, FA = 2e-2, 4e-2, 1421e-5
MOM, C0, L0 = 0.033, 4530.0, 0.07785

# Consistent initial angles (the test set's `init`).
BETA = -0.0617138900142764496358948458001
THETA = 0.0
GAMMA = 0.455279819163070380255912382449
PHI = 0.222668390165885884674473185609
DELTA = 0.487364979543842550225598953530
OMEGA = -0.222668390165885884674473185609
EPSILON = 1.23054744454982119249735015568


def add(*vs):
    return tuple(sum(c) for c in zip(*vs))


def scale(s, v):
    return tuple(s * c for c in v)


def unit(a):
    return (cos(a), sin(a))


def perp(v):
    """v turned by +90 degrees in the plane."""
    return (-v[1], v[0])


O = (0.0, 0.0)
A, B, C = (XA, YA), (XB, YB), (XC, YC)
F = scale(RR, unit(BETA))
w2 = unit(BETA + THETA)
E_ = add(F, scale(-D, w2))
w3 = (sin(GAMMA), -cos(GAMMA))  # from B towards E
DPT = add(B, scale(SD, unit(GAMMA)), scale(SC, (sin(GAMMA), -cos(GAMMA))))
P45 = add(A, scale(ZT, unit(DELTA)))
w4 = (sin(PHI + DELTA), -cos(PHI + DELTA))  # from P45 towards E
P67 = add(A, scale(U, (sin(EPSILON), -cos(EPSILON))))
w6 = unit(OMEGA + EPSILON)  # from P67 towards E

# The loops close at E to round-off.
for name, e in (("B-E", add(B, scale(SS, w3))), ("A-P45-E", add(P45, scale(E, w4))),
                ("A-P67-E", add(P67, scale(ZF, w6)))):
    gap = sqrt((e[0] - E_[0]) ** 2 + (e[1] - E_[1]) ** 2)
    assert gap < 1e-15, (name, gap)

CG = [
    scale(RA, unit(BETA)),
    add(F, scale(-DA, w2)),
    add(B, scale(SA, w3), scale(SB, perp(w3))),
    add(P45, scale(E - EA, w4)),
    add(A, scale(TA, unit(DELTA)), scale(TB, perp(unit(DELTA)))),
    add(P67, scale(ZF - FA, w6)),
    add(A, scale(UA, (sin(EPSILON), -cos(EPSILON))), scale(UB, unit(EPSILON))),
]


def p3(v):
    return f"[{v[0]!r}, {v[1]!r}, 0.0]"


def body(k, points, vectors):
    pts = ", ".join(f"{n} = {p3(p)}" for n, p in points)
    vecs = ", ".join(f"{n} = {p3(v)}" for n, v in vectors)
    i = I[k - 1]
    return f"""
[[system.bodies]]
name = "body{k}"
mass = {M[k - 1]!r}
cg = {p3(CG[k - 1])}
principal_inertia = [{i!r}, {i!r}, {i!r}]
points = {{ {pts} }}
vectors = {{ z = [0.0, 0.0, 1.0]{", " + vecs if vecs else ""} }}
"""


def joint(name, kind, parent, child, point, parent_point=None, axis=None, parent_axis=None):
    lines = [f'\n[[system.joints]]\nname = "{name}"\nkind = "{kind}"',
             f'parent = "{parent}"\nchild = "{child}"\npoint = "{point}"']
    if parent_point:
        lines.append(f'parent_point = "{parent_point}"')
    if axis:
        lines.append(f'axis = "{axis}"')
    if parent_axis:
        lines.append(f'parent_axis = "{parent_axis}"')
    return "\n".join(lines) + "\n"


out = [f'''name = "andrews-squeezer"
description = """
Andrews' squeezing mechanism: seven rigid bodies in the plane z = 0, one degree of
freedom, driven from rest by a constant torque of {MOM} N m on the crank against a
spring of {C0} N/m (Hairer & Wanner, Solving ODEs II, section VII.7; data, initial
angles and the reference state at t = 0.03 s from the CWI / Bari IVP test set,
problem "andrews"). No gravity. Each planar loop has one spherical and one universal
joint in place of two revolutes, so its constraints are independent in three
dimensions (tools/andrews_squeezer.py writes this file; tests/squeezer.rs checks the
angles at t = 0.03 s against the reference).
"""
gravity = [0.0, 0.0, 0.0]

[system.ground]
points = {{ a = {p3(A)}, b = {p3(B)}, c = {p3(C)} }}
''']
out.append(body(1, [("o", O), ("f", F)], []))
out.append(body(2, [("e", E_), ("f", F)], [("n", perp(w2))]))
out.append(body(3, [("b", B), ("d", DPT), ("e", E_)], []))
out.append(body(4, [("e", E_), ("p45", P45)], [("n", perp(w4))]))
out.append(body(5, [("a", A), ("p45", P45)], []))
out.append(body(6, [("e", E_), ("p67", P67)], [("n", perp(w6))]))
out.append(body(7, [("a", A), ("p67", P67)], []))
out += [
    joint("O", "revolute", "ground", "body1", "o", "origin", "z"),
    joint("F", "spherical", "body1", "body2", "f", "f"),
    joint("E3", "universal", "body2", "body3", "e", "e", "z", "n"),
    joint("B", "revolute", "ground", "body3", "b", "b", "z"),
    joint("A5", "revolute", "ground", "body5", "a", "a", "z"),
    joint("E4", "spherical", "body2", "body4", "e", "e"),
    joint("P45", "universal", "body5", "body4", "p45", "p45", "n", "z"),
    joint("A7", "revolute", "ground", "body7", "a", "a", "z"),
    joint("E6", "spherical", "body2", "body6", "e", "e"),
    joint("P67", "universal", "body7", "body6", "p67", "p67", "n", "z"),
]
out.append(f'''
[[system.springs]]
name = "spring"
body_a = "body3"
point_a = "d"
body_b = "ground"
point_b = "c"
stiffness = {C0!r}
rest_length = {L0!r}

[[system.loads]]
kind = "torque"
name = "drive"
joint = "O"
torque = {MOM!r}

[solver]
formulation = {{ kind = "index-1" }}
backend = {{ kind = "dopri5", rtol = 1e-8, atol = 1e-10 }}
t_end = 0.03
output_dt = 1e-4

[output]
path = "andrews-squeezer.h5"
''')
print("".join(out), end="")
