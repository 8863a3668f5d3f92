#!/usr/bin/env python3
"""Writes scenarios/robot_*.toml from the end-effector poses of thesis §6.2 (pure Python).

Frames (docs/results.md, "Frames of §6.2"):
  W  the thesis' ground frame: the arm's base turned 180° about z (URDF link `world`);
  E  KUKA's FLANGE frame, x out of the flange (URDF link `flange`);
  C  the camera's optical frame (URDF link `camera_link`): R_c^e = I, t_c^e = (0.04, 0,
     0.07) m, optical axis = z of E (a camera on the side of the flange).
RPY = Rz(phi) Ry(theta) Rx(psi), degrees, as in the thesis' tables.

Target placement: no single target is in view of every thesis pose through one rigid
camera mount (docs/results.md), so each scenario puts the 0.09 m square on the goal
camera's optical axis at the distance (from DISTANCES) that needs the smallest re-aiming
of the initial attitude, facing both views; the initial position is kept and the
initial attitude is re-aimed at the target by the smallest rotation; the auxiliary view
is the goal camera turned AUX_DEG about the target's x axis.

Experiments I and V use the goal t_y = -0.6 instead of the printed +0.6 (GOAL_Y_NOTE);
experiment I as printed is written to tests/data/ as the test of a `joint_limit` end.

Run from the repository root: python3 scenarios/robot_open/generate_robot_scenarios.py
"""
import math

# Camera optical frame in E (flange), assets/robots/kr16.urdf, joint `tool0-camera`.
DISTANCES = [0.5, 0.6, 0.7, 0.8, 0.9]
AUX_DEG = 10.0


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def mm(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mv(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def tr(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def scale(a, s):
    return [x * s for x in a]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def norm(a):
    n = math.sqrt(dot(a, a))
    return [x / n for x in a]


def col(r, j):
    return [r[0][j], r[1][j], r[2][j]]


def from_cols(x, y, z):
    return [[x[i], y[i], z[i]] for i in range(3)]


def axis_angle(axis, ang):
    k = norm(axis)
    c, s, v = math.cos(ang), math.sin(ang), 1 - math.cos(ang)
    x, y, z = k
    return [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]


def rpy(phi, theta, psi):
    d = math.radians
    return mm(rz(d(phi)), mm(ry(d(theta)), rx(d(psi))))


def to_rpy(r):
    theta = -math.asin(max(-1.0, min(1.0, r[2][0])))
    phi = math.atan2(r[1][0], r[0][0])
    psi = math.atan2(r[2][1], r[2][2])
    return [math.degrees(phi), math.degrees(theta), math.degrees(psi)]


def angle_between(a, b):
    return math.degrees(math.acos(max(-1.0, min(1.0, dot(norm(a), norm(b))))))


R_EC = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
T_EC = [0.04, 0.0, 0.07]


def camera(p, r):
    """Camera centre and rotation in W of the flange pose (p, r)."""
    return add(p, mv(r, T_EC)), mm(r, R_EC)


def reaim(p, r, target):
    """Smallest rotation of the flange attitude (position kept) that puts the target on
    the camera's optical axis; returns the new attitude and the angle (deg)."""
    r0 = r
    for _ in range(50):
        c, rc = camera(p, r)
        z = col(rc, 2)
        d = norm(sub(target, c))
        ax = cross(z, d)
        s = math.sqrt(dot(ax, ax))
        if s < 1e-13:
            break
        r = mm(axis_angle(ax, math.atan2(s, dot(z, d))), r)
    total = mm(r, tr(r0))
    ang = math.degrees(math.acos(max(-1.0, min(1.0, (total[0][0] + total[1][1] + total[2][2] - 1) / 2))))
    return r, ang


def place(pi, ai, pg, ag):
    rg = rpy(*ag)
    cg, rcg = camera(pg, rg)
    best = None
    for dist in DISTANCES:
        target = add(cg, scale(col(rcg, 2), dist))
        ri, ang = reaim(pi, rpy(*ai), target)
        if best is None or ang < best[2] - 1e-9:
            best = (dist, target, ang, ri)
    dist, target, ang, ri = best
    ci, _ = camera(pi, ri)
    # Target frame: z into the plane, away from both cameras; x horizontal.
    zt = norm(scale(add(norm(sub(ci, target)), norm(sub(cg, target))), -1.0))
    xt = norm(cross([0.0, 0.0, 1.0], zt))
    yt = cross(zt, xt)
    rt = from_cols(xt, yt, zt)
    # Auxiliary: the goal flange pose turned AUX_DEG about the target's x axis.
    q = axis_angle(xt, math.radians(AUX_DEG))
    pa = add(target, mv(q, sub(pg, target)))
    ra = mm(q, rg)
    return dict(dist=dist, target=target, rt=rt, ang=ang, ri=ri, pa=pa, ra=ra)


A = ((-0.8, -0.16, 0.62), (-112, 30, 0))
B = ((-0.8, -0.1, 0.4), (-137.5, 33.2, -5.7))
C = ((-0.8, -0.16, 0.4), (-137.5, 35.5, -17.2))
K_INIT = ((-0.8, -0.16, 0.62), (-112.97, 28.65, 0))
# §6.2.4 lost the goal position: its attitude is §6.2.1's goal, so §6.2.1's position.
K_GOAL = ((-0.9, -0.4, 0.8), (-95.11, 18.79, 48.59))

# Experiments I and V print the goal position (-1.2, 0.6, 0.8). There the printed goal
# attitude is reachable only with the elbow below the shoulder-wrist line and the
# initial poses only above it, so no continuous motion joins them (docs/results.md).
# With t_y = -0.6 both goals are reachable with the elbow up, and the views agree better
# (initial re-aim 61.3 -> 33.9 deg for I, 43.6 -> 26.9 deg for V): read as a lost sign.
GOAL_Y_NOTE = ("The thesis prints the goal t_y = 0.6; this file uses t_y = -0.6 (a lost sign: "
               "docs/results.md, \"Target placement and lost numbers\").")
EXPERIMENTS = [
    ("robot_exp00_no_planning", "§6.2.1: first trial, no planning, small displacement.", False,
     ((-0.9, -0.4, 0.9), (-89.4, 17.8, 34.3)), ((-0.9, -0.4, 0.8), (-95.1, 18.79, 48.58)), None),
    ("robot_exp01", "§6.2.2 experiment I (ad hoc target).", True, A,
     ((-1.2, -0.6, 0.8), (-37, -31.5, 40)), GOAL_Y_NOTE),
    ("robot_exp02", "§6.2.2 experiment II (ad hoc target).", True, A,
     ((-0.8, -0.3, 1.2), (-91.7, 23, 83)), None),
    ("robot_exp03", "§6.2.2 experiment III (ad hoc target).", True, A,
     ((-0.65, -0.55, 0.9), (-68.8, 34.4, 51.6)), None),
    ("robot_exp04", "§6.2.2 experiment IV (ad hoc target).", True,
     ((-0.67, -0.5, 0.6), (-91.7, 23, 83.1)), ((-0.8, -0.3, 0.9), (-68.8, 22.9, 54.4)),
     "The thesis lost experiment IV's goal t_y, t_z; this file uses t_y = -0.3, t_z = 0.9."),
    ("robot_exp05", "§6.2.2 experiment V (ad hoc target).", True, B,
     ((-1.2, -0.6, 0.8), (-37, -31.5, 65.9)), GOAL_Y_NOTE),
    ("robot_exp06", "§6.2.2 experiment VI (ad hoc target).", True, B,
     ((-0.8, -0.3, 1.2), (-91.7, 22.9, 83.1)), None),
    ("robot_exp07", "§6.2.2 experiment VII (ad hoc target).", True, B,
     ((-0.8, 0.3, 1.2), (-80.2, 29.9, 68.8)), None),
    ("robot_exp08", "§6.2.2 experiment VIII (ad hoc target).", True, C,
     ((-0.67, -0.5, 0.6), (-68.75, 22.9, 54.4)), None),
    ("robot_exp09", "§6.2.2 experiment IX (ad hoc target).", True, C,
     ((-0.65, -0.55, 1.15), (-68.75, 34.4, 45.8)), None),
    ("robot_exp10", "§6.2.2 experiment X (ad hoc target).", True, C,
     ((-0.65, -0.55, 0.7), (-68.7, 28.6, 45.8)), None),
]
CALIB = [
    (0, (1120.10, 1120.19, 342.05, 199.57)),
    (10, (1008.09, 1008.17, 307.85, 179.61)),
    (20, (896.08, 896.15, 273.64, 159.66)),
    (30, (784.07, 784.13, 239.43, 139.70)),
    (40, (672.06, 672.11, 205.23, 119.74)),
]
# §6.2.4 runs with the default adaptive depth filter: its model check (control/depth.rs)
# detects the calibration error and keeps it out of the depths; see docs/results.md
# ("Coarse calibration").


def fmt(v):
    return "[" + ", ".join(f"{x:.6f}" for x in v) + "]"


def pose(table, p, r):
    return f"[{table}]\nposition_m = {fmt(p)}\neuler = \"rpy\"\nangles_deg = {fmt(to_rpy(r))}\n"


def write(name, title, planning, init, goal, note, intr=None, depth=None, folder="scenarios",
          status="converged"):
    g = place(init[0], init[1], goal[0], goal[1])
    lines = [f"# Thesis {title}",
             "# Thesis §6.2 end-effector poses E in W (RPY = Rz(φ)Ry(θ)Rx(ψ), degrees); W is the",
             "# arm's base turned 180° about z, E is KUKA's flange frame (x out of the flange):",
             "# docs/results.md, \"Frames of §6.2\". Generated by",
             "# scenarios/robot_open/generate_robot_scenarios.py."]
    if note:
        lines.append(f"# {note}")
    lines += ["# Target placement (docs/results.md): the 0.09 m square is on the goal camera's",
              f"# optical axis at {g['dist']:.2f} m, facing both views; the initial attitude is",
              f"# re-aimed at it by the smallest rotation ({g['ang']:.1f}°; thesis initial RPY",
              f"# {list(init[1])}). The auxiliary view is the goal view turned {AUX_DEG:.0f}° about the target."]
    out = "\n".join(lines) + f"\nname = \"{name}\"\nplatform = \"robot\"\n\n"
    out += "[camera]\nfx = 1120.10\nfy = 1120.19\ncx = 342.05\ncy = 199.57\nwidth = 640\nheight = 480\n\n"
    if intr:
        out += ("[camera.controller_intrinsics]   # thesis §6.2.4 table: what the planner and controller use\n"
                f"fx = {intr[0]}\nfy = {intr[1]}\ncx = {intr[2]}\ncy = {intr[3]}\n\n")
    out += "[target]\nkind = \"planar\"\nsquare_side_m = 0.09\n\n"
    out += pose("target.pose_in_world", g["target"], g["rt"]) + "\n"
    out += ("[robot]\nurdf = \"../assets/robots/kr16.urdf\"\nbase_link = \"world\"\n"
            "tip_link = \"flange\"\ncamera_link = \"camera_link\"\n\n").replace(
        "../assets", "../" * folder.count("/") + "../assets")
    out += pose("poses.initial", list(init[0]), g["ri"]) + "\n"
    out += pose("poses.goal", list(goal[0]), rpy(*goal[1])) + "\n"
    out += pose("poses.auxiliary", g["pa"], g["ra"]) + "\n"
    if depth:
        out += f"[depth]\n{depth}\n\n"
    out += (f"[planner]\nenabled = {'true' if planning else 'false'}\nduration_s = 10\n\n"
            "[stop]\nmax_time_s = 30\nimage_rms_px = 0.05   # f32 physics leaves ~1e-2 px of jitter\n\n"
            f"[expect]\nstatus = \"{status}\"\n")
    with open(f"{folder}/{name}.toml", "w") as f:
        f.write(out)
    print(f"{name}: target at {g['dist']:.2f} m, re-aim {g['ang']:.1f}°")


def main():
    for e in EXPERIMENTS:
        write(*e)
    for pct, intr in CALIB:
        write(f"robot_calib_{pct:02d}",
              f"§6.2.4 coarse calibration, {pct} % error on K (controller and planner use the table's K; the renderer the true K).",
              True, K_INIT, K_GOAL,
              "The thesis lost the goal position of §6.2.4; its attitude is §6.2.1's goal, so this file uses §6.2.1's goal position (-0.9, -0.4, 0.8).",
              intr)
    # Experiment I as printed (goal t_y = +0.6), kept as a test of the `joint_limit` end
    # (tests/robot_scenarios.rs): the goal needs the elbow down, the initial pose has it up.
    write("robot_exp01_as_printed", "§6.2.2 experiment I with the goal as printed (t_y = +0.6).",
          True, A, ((-1.2, 0.6, 0.8), (-37, -31.5, 40)),
          "Not a shipped scenario: the test that a run into a joint limit ends `joint_limit`.",
          folder="tests/data", status="joint_limit")


if __name__ == "__main__":
    main()
