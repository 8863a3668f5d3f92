#!/usr/bin/env python3
"""Writes scenarios/robot_*.toml from the end-effector poses of thesis §6.2 (pure Python).

Frames (docs/results.md, "Frames of §6.2"):
  W  the thesis' ground frame: the arm's base turned 180° about z (URDF link `world`);
  E  KUKA's FLANGE frame, x out of the flange (URDF link `flange`);
  C  the camera's optical frame (URDF link `camera_link`): R_c^e = I, t_c^e = (0.04, 0,
     0.07) m, optical axis = z of E (a camera on the side of the flange).
RPY = Rz(phi) Ry(theta) Rx(psi), degrees, as in the thesis' tables.

Target placement (docs/results.md, "Target placement and lost numbers"): the thesis does
not say where its target was, so each experiment gets its own pose of the 0.09 m square,
as a real set-up would: `place_experiment` searches the target's position and
orientation for which the printed initial, goal and auxiliary views all see every dot
(DOT_RADIUS_M) wholly inside the image with SPARE_PX to spare, at a depth inside
DEPTH_RANGE_M, and face the target (its normal within MAX_OBLIQUITY_DEG of the line to
each camera). The target need not be on any optical axis. Where no pose satisfies the
printed views, the initial attitude is re-aimed by the smallest rotation (position kept;
bisection on the angle) for which one does; the goal pose is kept. Where that placement
does not converge, the search starts from a larger re-aim (MIN_REAIM_DEG, found by
running the scenarios). The auxiliary view is the goal view turned AUX_DEG about the
target towards its normal. Each file states the re-aim angle and the distance of its
task (initial-to-goal camera motion) to the thesis'. `place_target` takes any target's
points and any camera poses.

Experiments I and V use the goal t_y = -0.6 instead of the printed +0.6 (GOAL_Y_NOTE);
experiment I as printed is written to tests/data/ as the test of the joint-space plan
check (`plan_infeasible`; without the check the run ends `joint_limit`), with
the target on the goal camera's optical axis (`solve_axis`).

Run from the repository root: python3 scenarios/robot_open/generate_robot_scenarios.py
(prints the table of docs/results.md, "Target placement and lost numbers"); scenario names
as arguments write only those.
"""
import math
import sys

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


# Camera optical frame in E (flange), assets/robots/kr16.urdf, joint `tool0-camera`.
R_EC = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
T_EC = [0.04, 0.0, 0.07]


def camera(p, r, mount=None):
    """Camera centre and rotation in W of the flange pose (p, r); mount: (R_c^e, t_c^e)."""
    r_ec, t_ec = mount or (R_EC, T_EC)
    return add(p, mv(r, t_ec)), mm(r, r_ec)


def aim(p, r, target, mount=None):
    """Smallest rotation of the flange attitude (position kept) that puts the target on
    the camera's optical axis: the start of the placement search."""
    for _ in range(50):
        c, rc = camera(p, r, mount)
        z = col(rc, 2)
        d = norm(sub(target, c))
        ax = cross(z, d)
        s = math.sqrt(dot(ax, ax))
        if s < 1e-13:
            break
        r = mm(axis_angle(ax, math.atan2(s, dot(z, d))), r)
    return r


def facing(target, ci, cg):
    """Target frame at `target` facing both camera centres (z into the plane, away from
    the cameras; x horizontal)."""
    zt = norm(scale(add(norm(sub(ci, target)), norm(sub(cg, target))), -1.0))
    xt = norm(cross([0.0, 0.0, 1.0], zt))
    return from_cols(xt, cross(zt, xt), zt)


def axis_start(pi, ri, pg, rg, mount=None, distances=(0.5, 0.6, 0.7, 0.8, 0.9)):
    """A feasible start: the target on the goal camera's optical axis (at the distance
    needing the least aiming), the initial attitude aimed at it."""
    cg, rcg = camera(pg, rg, mount)
    best = None
    for dist in distances:
        target = add(cg, scale(col(rcg, 2), dist))
        ra = aim(pi, ri, target, mount)
        ang = rot_angle(mm(ra, tr(ri)))
        if best is None or ang < best[0] - 1e-9:
            best = (ang, target, ra)
    ang, target, ra = best
    ci, _ = camera(pi, ra, mount)
    return target, facing(target, ci, cg), ra, ang

# ---------------------------------------------------------------------------------------
# Target placement: an optimization over the target's pose (and the smallest re-aiming).
# ---------------------------------------------------------------------------------------

IMAGE = dict(fx=1120.10, fy=1120.19, cx=342.05, cy=199.57, width=640, height=480)
DOT_RADIUS_M = 0.0075   # the rendered dots' radius (render.dot_radius_m default)
SPARE_PX = 10.0         # every dot wholly inside the image with this many pixels to spare
MAX_OBLIQUITY_DEG = 50.0  # angle between the target's normal and the line to each camera
DEPTH_RANGE_M = (0.35, 1.2)  # target centre's depth in every view
AUX_DEG = 10.0


def rotvec(w):
    """Rotation matrix of the rotation vector w (radians)."""
    a = math.sqrt(dot(w, w))
    if a < 1e-15:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    return axis_angle(w, a)


def rot_angle(r):
    """Rotation angle (deg) of the rotation matrix r."""
    c = (r[0][0] + r[1][1] + r[2][2] - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def view_slack(points_w, normal, centre, rot, image=IMAGE):
    """Worst slack of one view (pixels; > 0: satisfied) over the constraints: every point
    in front of the camera at a depth inside DEPTH_RANGE_M (checked on the centroid),
    its dot wholly inside the image with SPARE_PX to spare, and the target's normal
    (towards the cameras) within MAX_OBLIQUITY_DEG of the line to the camera."""
    rt = tr(rot)
    worst = float("inf")
    centroid = scale([sum(p[i] for p in points_w) for i in range(3)], 1.0 / len(points_w))
    zc = mv(rt, sub(centroid, centre))[2]
    worst = min(worst, (zc - DEPTH_RANGE_M[0]) * 1000.0, (DEPTH_RANGE_M[1] - zc) * 1000.0)
    for p in points_w:
        x, y, z = mv(rt, sub(p, centre))
        if z < 0.05:
            worst = min(worst, (z - 0.05) * 1e4 - 1000.0)
            continue
        u = image["fx"] * x / z + image["cx"]
        v = image["fy"] * y / z + image["cy"]
        m = SPARE_PX + image["fx"] * DOT_RADIUS_M / z
        worst = min(worst, u - m, image["width"] - m - u, v - m, image["height"] - m - v)
    obl = angle_between(normal, sub(centre, centroid))
    return min(worst, (MAX_OBLIQUITY_DEG - obl) * 10.0)


def nelder_mead(f, x0, step, iters=1500, tol=1e-9):
    """Minimizes f from x0 (pure Python Nelder–Mead; step: the initial simplex's size)."""
    n = len(x0)
    pts = [list(x0)] + [[x0[j] + (step[j] if j == i else 0.0) for j in range(n)] for i in range(n)]
    vals = [f(p) for p in pts]
    for _ in range(iters):
        order = sorted(range(n + 1), key=lambda k: vals[k])
        pts = [pts[k] for k in order]
        vals = [vals[k] for k in order]
        if abs(vals[-1] - vals[0]) < tol and max(abs(pts[-1][j] - pts[0][j]) for j in range(n)) < 1e-9:
            break
        c = [sum(p[j] for p in pts[:-1]) / n for j in range(n)]
        xr = [c[j] + (c[j] - pts[-1][j]) for j in range(n)]
        fr = f(xr)
        if fr < vals[0]:
            xe = [c[j] + 2.0 * (c[j] - pts[-1][j]) for j in range(n)]
            fe = f(xe)
            pts[-1], vals[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < vals[-2]:
            pts[-1], vals[-1] = xr, fr
        else:
            xc = [c[j] + 0.5 * (pts[-1][j] - c[j]) for j in range(n)]
            fc = f(xc)
            if fc < vals[-1]:
                pts[-1], vals[-1] = xc, fc
            else:
                for k in range(1, n + 1):
                    pts[k] = [pts[0][j] + 0.5 * (pts[k][j] - pts[0][j]) for j in range(n)]
                    vals[k] = f(pts[k])
    k = min(range(n + 1), key=lambda k: vals[k])
    return pts[k], vals[k]


def place_target(points, views, start, extra=0, restarts=4):
    """The target pose that every view sees best: maximizes the worst `view_slack` over
    the views.

    points: the target's points in its own frame (the target's normal towards the cameras
      is −z of that frame); any target kind that is a set of points.
    views: function (target position, target rotation, extra parameters) → list of
      camera poses (centre, rotation in W) — fixed poses, or poses that depend on the
      target (an auxiliary view about it) or on `extra` further free parameters.
    start: (position, rotation, extra values) to start from.
    Returns (position, rotation, extra values, worst slack in pixels)."""
    p0, r0, e0 = start

    def unpack(x):
        return add(p0, x[0:3]), mm(rotvec(x[3:6]), r0), x[6:]

    def cost(x):
        p, r, e = unpack(x)
        pts = [add(p, mv(r, q)) for q in points]
        n = scale(col(r, 2), -1.0)
        return -min(view_slack(pts, n, c, rc) for c, rc in views(p, r, e))

    x = [0.0] * 6 + list(e0)
    fx = cost(x)
    for k in range(restarts):
        s = 0.05 / (k + 1)
        x, fx = nelder_mead(cost, x, [s, s, s, 0.2 / (k + 1), 0.2 / (k + 1), 0.2 / (k + 1)]
                            + [0.2 / (k + 1)] * extra)
    p, r, e = unpack(x)
    return p, r, e, -fx


def log_rot(r):
    """Rotation vector (radians) of the rotation matrix r (angle < π)."""
    a = math.radians(rot_angle(r))
    if a < 1e-12:
        return [0.0, 0.0, 0.0]
    v = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]]
    return scale(v, a / (2 * math.sin(a)))


def task_views(pi, ri, pg, rg, mount):
    """The views of one experiment as a function of the target pose and of the re-aim
    parameters: the initial camera (flange attitude turned by the re-aim), the goal camera
    and the auxiliary one (the goal flange pose turned by `aux_turn`)."""
    cg, rcg = camera(pg, rg, mount)

    def views(p, r, e, alpha):
        ci, rci = camera(pi, mm(rotvec(reaim_vector(e, alpha)), ri), mount)
        q = aux_turn(p, r, cg)
        ca = add(p, mv(q, sub(cg, p)))
        return [(ci, rci), (cg, rcg), (ca, mm(q, rcg))]
    return views


def aux_turn(p, r, cg):
    """Rotation taking the goal view to the auxiliary one: AUX_DEG about an axis through
    the target's origin p, in the target's plane, that turns the goal camera (centre cg)
    towards the target's normal (so the auxiliary view is the less oblique; the target's
    x axis if the goal view is frontal)."""
    n = scale(col(r, 2), -1.0)
    k = cross(sub(cg, p), n)
    if math.sqrt(dot(k, k)) < 1e-9:
        k = col(r, 0)
    return axis_angle(k, math.radians(AUX_DEG))


def reaim_vector(e, alpha):
    """Re-aim rotation vector inside the ball of radius alpha (radians) from 3 free
    parameters e (so that the best slack does not decrease with alpha)."""
    if alpha == 0.0 or not e:
        return [0.0, 0.0, 0.0]
    n = math.sqrt(dot(e, e))
    return scale(e, alpha / max(1.0, n))


def place_experiment(points, pi, ri, pg, rg, mount=None, start=None, bisections=10):
    """Target pose and initial flange attitude of one experiment: the printed poses if some
    target pose satisfies every view's constraints (`view_slack` ≥ 0) with the printed
    initial attitude; otherwise the smallest re-aiming of the initial attitude (position
    kept) for which one does (bisection on the re-aim angle). The goal pose is kept.

    start: a feasible (target position, target rotation, initial flange attitude) to
    start from. Returns a dict: target position `p` and rotation `r`, initial attitude
    `ri`, re-aim angle `ang` (deg), worst slack `slack` (px)."""
    mount = mount or (R_EC, T_EC)
    views = task_views(pi, ri, pg, rg, mount)
    p0, r0, ri0 = start
    p, r, _, s = place_target(points, lambda p, r, e: views(p, r, e, 0.0), (p0, r0, []))
    if s >= 0.0:
        return dict(p=p, r=r, ri=ri, ang=0.0, slack=s)
    w0 = log_rot(mm(ri0, tr(ri)))
    hi = math.sqrt(dot(w0, w0))
    best = None
    for _ in range(8):  # a feasible upper bound
        e0 = scale(w0, 1.0 / hi) if hi > 0 else [0.0, 0.0, 1e-3]
        p, r, e, s = place_target(points, lambda p, r, e: views(p, r, e, hi), (p0, r0, e0), extra=3)
        if s >= 0.0:
            best = (hi, p, r, e, s)
            break
        hi *= 1.25
    if best is None:
        raise RuntimeError("no target pose found even with a large re-aiming")
    lo = 0.0
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        _, bp, br, be, _ = best
        p, r, e, s = place_target(points, lambda p, r, e: views(p, r, e, mid), (bp, br, be), extra=3)
        if s >= 0.0:
            hi, best = mid, (mid, p, r, e, s)
        else:
            lo = mid
    alpha, p, r, e, s = best
    rnew = mm(rotvec(reaim_vector(e, alpha)), ri)
    return dict(p=p, r=r, ri=rnew, ang=rot_angle(mm(rnew, tr(ri))), slack=s)


SQUARE = [[-0.045, -0.045, 0.0], [0.045, -0.045, 0.0], [0.045, 0.045, 0.0], [-0.045, 0.045, 0.0]]


def relative(ci, rci, cg, rcg):
    """Initial-to-goal camera motion: rotation and translation in the initial frame."""
    return mm(tr(rci), rcg), mv(tr(rci), sub(cg, ci))


def task_distance(pi, ri_thesis, ri, pg, rg, mount=None):
    """Rotation (deg) and translation (m) from the initial to the goal camera, thesis as
    printed and shipped, and the shipped motion's distance to the thesis' (rotation angle
    between the two relative rotations, deg; norm of the difference of the relative
    translations, m)."""
    cg, rcg = camera(pg, rg, mount)
    rt, tt = relative(*camera(pi, ri_thesis, mount), cg, rcg)
    rs, ts = relative(*camera(pi, ri, mount), cg, rcg)
    n = lambda v: math.sqrt(dot(v, v))  # noqa: E731
    return dict(rot_thesis=rot_angle(rt), rot=rot_angle(rs), tr_thesis=n(tt), tr=n(ts),
                d_rot=rot_angle(mm(rs, tr(rt))), d_tr=n(sub(ts, tt)))


def view_figures(points, p, r, views):
    """Per view: the smallest distance (px) of a dot's edge to the image border, the
    obliquity (deg) and the depth of the target's centre (m)."""
    pts = [add(p, mv(r, q)) for q in points]
    n = scale(col(r, 2), -1.0)
    out = []
    for c, rc in views:
        rt = tr(rc)
        edge = float("inf")
        for q in pts:
            x, y, z = mv(rt, sub(q, c))
            u = IMAGE["fx"] * x / z + IMAGE["cx"]
            v = IMAGE["fy"] * y / z + IMAGE["cy"]
            m = IMAGE["fx"] * DOT_RADIUS_M / z
            edge = min(edge, u - m, IMAGE["width"] - m - u, v - m, IMAGE["height"] - m - v)
        out.append((edge, angle_between(n, sub(c, p)), mv(rt, sub(p, c))[2]))
    return out


_CACHE = {}


def solve(init, goal, mount=None, min_reaim=0.0):
    """Placement of one task (init, goal: printed flange position and RPY), cached.
    min_reaim (deg): the initial attitude is first turned by this angle towards the axis
    start's (for a printed pose the run cannot start from, MIN_REAIM_DEG)."""
    key = (repr(init), repr(goal), repr(mount), min_reaim)
    if key not in _CACHE:
        pi, ri = list(init[0]), rpy(*init[1])
        pg, rg = list(goal[0]), rpy(*goal[1])
        target, rt, ra, axis_ang = axis_start(pi, ri, pg, rg, mount)
        rf = ri
        if min_reaim > 0.0:
            w = log_rot(mm(ra, tr(ri)))
            rf = mm(rotvec(scale(w, math.radians(min_reaim) / math.sqrt(dot(w, w)))), ri)
        g = place_experiment(SQUARE, pi, rf, pg, rg, mount, start=(target, rt, ra))
        g["ang"] = rot_angle(mm(g["ri"], tr(ri)))
        views = task_views(pi, ri, pg, rg, mount or (R_EC, T_EC))(g["p"], g["r"], [], 0.0)
        views[0] = camera(pi, g["ri"], mount)
        g["min_reaim"] = min_reaim
        g["views"] = view_figures(SQUARE, g["p"], g["r"], views)
        g["task"] = task_distance(pi, ri, g["ri"], pg, rg, mount)
        g["axis"] = task_distance(pi, ri, ra, pg, rg, mount)
        g["axis_ang"] = axis_ang
        q = aux_turn(g["p"], g["r"], camera(pg, rg, mount)[0])
        g["pa"] = add(g["p"], mv(q, sub(pg, g["p"])))
        g["ra"] = mm(q, rg)
        _CACHE[key] = g
    return _CACHE[key]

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
# Tasks that do not converge from the placement of least re-aiming, and the smallest
# re-aim (deg, towards the axis start; tried in 1° steps, 0.5° for IX) from which the
# search then converges, projected and rendered: from exp00's printed initial pose, and
# from it turned by up to 6°, the arm's move into the view drives A2 into its 35° limit
# (`joint_limit` at t = 0.9 s); the least re-aiming of IX (0°), VI (4.5°) and §6.2.4
# (14.3°) puts the target at the margins' bound, and a point leaves the image along the
# path (IX; VI on rendered images; calib_40, whose plan is made with the 40 % error on K,
# loses a point at 15° and times out rendered at 15.6°).
MIN_REAIM_DEG = {"robot_exp00_no_planning": 7.0, "robot_exp06": 5.0, "robot_exp09": 0.5,
                 **{f"robot_calib_{p:02d}": 16.0 for p in (0, 10, 20, 30, 40)}}
MIN_REAIM_WHY = {"robot_exp00_no_planning": "the printed pose and up to 6° end `joint_limit` on A2",
                 "robot_exp06": "the target at the margins' bound, a point leaves the rendered image",
                 "robot_exp09": "the target at the margins' bound, a point leaves the image",
                 **{f"robot_calib_{p:02d}": "calib_40 loses a point, or times out rendered"
                    for p in (0, 10, 20, 30, 40)}}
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


def placement_comment(name, g, init):
    t = g["task"]
    (ei, oi, zi), (eg, og, zg), (ea, oa, za) = g["views"]
    if g["min_reaim"] > 0.0:
        reaim = (f"# camera, searched from the initial attitude turned {g['min_reaim']:.1f}° towards the axis start\n"
                 f"# (smaller re-aims: {MIN_REAIM_WHY[name]}): re-aim\n"
                 f"# {g['ang']:.1f}° (thesis initial RPY {list(init[1])});")
    elif g["ang"] > 0.0:
        reaim = (f"# camera. No pose does for the printed views: the initial attitude is re-aimed by\n"
                 f"# the smallest rotation that allows one, {g['ang']:.1f}° (thesis initial RPY {list(init[1])});")
    else:
        reaim = "# camera. The printed initial, goal and auxiliary views allow one with no re-aiming;"
    return "\n".join([
        "# Target placement (docs/results.md, \"Target placement and lost numbers\"): the 0.09 m",
        "# square's pose is searched (generator, `place_experiment`) so that every dot is wholly",
        f"# inside the image with ≥ {SPARE_PX:.0f} px to spare, at {DEPTH_RANGE_M[0]}–{DEPTH_RANGE_M[1]} m, "
        f"its normal within {MAX_OBLIQUITY_DEG:.0f}° of each",
        reaim,
        f"# the auxiliary view is the goal view turned {AUX_DEG:.0f}° about the target towards its normal. Dot edge to",
        f"# the image border / obliquity / depth: initial {ei:.0f} px / {oi:.1f}° / {zi:.2f} m, goal",
        f"# {eg:.0f} px / {og:.1f}° / {zg:.2f} m, auxiliary {ea:.0f} px / {oa:.1f}° / {za:.2f} m.",
        f"# Task (initial → goal camera): rotation {t['rot']:.1f}° (thesis {t['rot_thesis']:.1f}°), "
        f"translation {t['tr']:.3f} m",
        f"# (thesis {t['tr_thesis']:.3f} m); off the thesis' motion by {t['d_rot']:.1f}° and "
        f"{1000 * t['d_tr']:.0f} mm.",
    ])


def write(name, title, planning, init, goal, note, intr=None, depth=None, folder="scenarios",
          status="converged", axis=False):
    if ONLY and name not in ONLY:
        return
    g = solve_axis(init, goal) if axis else solve(init, goal, min_reaim=MIN_REAIM_DEG.get(name, 0.0))
    lines = [f"# Thesis {title}",
             "# Thesis §6.2 end-effector poses E in W (RPY = Rz(φ)Ry(θ)Rx(ψ), degrees); W is the",
             "# arm's base turned 180° about z, E is KUKA's flange frame (x out of the flange):",
             "# docs/results.md, \"Frames of §6.2\". Generated by",
             "# scenarios/robot_open/generate_robot_scenarios.py."]
    if note:
        lines.append(f"# {note}")
    if axis:
        lines += ["# Target placement: the 0.09 m square on the goal camera's optical axis at "
                  f"{g['dist']:.2f} m, facing",
                  f"# both views; the initial attitude aimed at it ({g['ang']:.1f}°); the auxiliary view "
                  f"is the goal view turned {AUX_DEG:.0f}°",
                  "# about the target's x axis (`solve_axis`: the searched placement's auxiliary pose is out of reach)."]
    else:
        lines.append(placement_comment(name, g, init))
    out = "\n".join(lines) + f"\nname = \"{name}\"\nplatform = \"robot\"\n\n"
    out += "[camera]\nfx = 1120.10\nfy = 1120.19\ncx = 342.05\ncy = 199.57\nwidth = 640\nheight = 480\n\n"
    if intr:
        out += ("[camera.controller_intrinsics]   # thesis §6.2.4 table: what the planner and controller use\n"
                f"fx = {intr[0]}\nfy = {intr[1]}\ncx = {intr[2]}\ncy = {intr[3]}\n\n")
    out += "[target]\nkind = \"planar\"\nsquare_side_m = 0.09\n\n"
    out += pose("target.pose_in_world", g["p"], g["r"]) + "\n"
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
    if axis:
        return
    t, a = g["task"], g["axis"]
    print(f"| {name} | {g['axis_ang']:.1f} | {g['ang']:.1f} | {a['rot']:.1f} / {t['rot']:.1f} / "
          f"{t['rot_thesis']:.1f} | {a['tr']:.3f} / {t['tr']:.3f} / {t['tr_thesis']:.3f} | "
          f"{t['d_rot']:.1f}, {1000 * t['d_tr']:.0f} | {g['slack']:.1f} |")


def solve_axis(init, goal):
    """The axis start as the placement (for the `joint_limit` fixture): the target on the
    goal camera's optical axis, the initial attitude aimed at it, the auxiliary view the
    goal view turned AUX_DEG about the target's x axis."""
    pi, ri = list(init[0]), rpy(*init[1])
    pg, rg = list(goal[0]), rpy(*goal[1])
    target, rt, ra, ang = axis_start(pi, ri, pg, rg)
    q = axis_angle(col(rt, 0), math.radians(AUX_DEG))
    cg, rcg = camera(pg, rg)
    return dict(p=target, r=rt, ri=ra, ang=ang, dist=math.sqrt(dot(sub(target, cg), sub(target, cg))),
                pa=add(target, mv(q, sub(pg, target))), ra=mm(q, rg))


ONLY = []  # scenario names: write only these (main: the command line's)


def main():
    ONLY[:] = sys.argv[1:]
    print("| scenario | axis re-aim | re-aim | rotation axis / now / thesis (deg) | "
          "translation axis / now / thesis (m) | off thesis (deg, mm) | worst slack (px) |")
    for e in EXPERIMENTS:
        write(*e)
    for pct, intr in CALIB:
        write(f"robot_calib_{pct:02d}",
              f"§6.2.4 coarse calibration, {pct} % error on K (controller and planner use the table's K; the renderer the true K).",
              True, K_INIT, K_GOAL,
              "The thesis lost the goal position of §6.2.4; its attitude is §6.2.1's goal, so this file uses §6.2.1's goal position (-0.9, -0.4, 0.8).",
              intr)
    # Experiment I as printed (goal t_y = +0.6), kept as a test of the plan check
    # (tests/robot_scenarios.rs): the goal needs the elbow down, the initial pose has it up.
    write("robot_exp01_as_printed", "§6.2.2 experiment I with the goal as printed (t_y = +0.6).",
          True, A, ((-1.2, 0.6, 0.8), (-37, -31.5, 40)),
          "Not a shipped scenario: the test that the plan is checked in joint space before the\n"
          "# arm moves (it ends `plan_infeasible`; with `[robot] plan_check = false` the run\n"
          "# drives into A5's limit and ends `joint_limit`).",
          folder="tests/data", status="plan_infeasible", axis=True)


if __name__ == "__main__":
    main()
