#!/usr/bin/env python3
"""Where to put a target and the camera for a robot task given by end-effector poses
(thesis §6.2: the printed poses of the flange E in W, the target and the hand-eye
transform not printed). Used by generate_robot_scenarios.py (§6.2.1, §6.2.2, §6.2.4)
and meant for any further task given that way (§6.2.3's natural targets): any target
that is a set of points in its own plane frame, any camera poses.

- `place_experiment`: the target's pose (position and orientation) for which the
  initial, goal and auxiliary views all see every point's dot wholly inside the image
  with SPARE_PX to spare, at a depth inside DEPTH_RANGE_M, the target facing every view
  (its normal within MAX_OBLIQUITY_DEG of the line to each camera); the target need not
  be on any optical axis. The printed initial attitude is kept where such a pose exists;
  otherwise it is re-aimed by the smallest rotation (position kept; bisection on the
  angle) for which one does. The goal pose is kept; the auxiliary view is the goal view
  turned AUX_DEG about the target towards its normal (`aux_turn`).
- `choose_mount`: the one hand-eye transform for a set of tasks that minimizes their
  total re-aim estimate (`reaim_estimate`, numpy: a grid of the target's centre in the
  goal view, the target taken as a disc of its circumradius), over the sphere of
  optical axes and the roll about them (a grid, then Nelder–Mead), the camera's body
  turning about a fixed point of the end effector.
- `task_distance`: how far a placed task is from the printed one (the initial-to-goal
  camera rotation and translation).

Pure Python but for `reaim_estimate` and `choose_mount` (numpy).
"""
import math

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


def camera(p, r, mount):
    """Camera centre and rotation in W of the end-effector pose (p, r); mount: the
    hand-eye transform (4.3) (R_c^e, t_c^e)."""
    r_ec, t_ec = mount
    return add(p, mv(r, t_ec)), mm(r, r_ec)


def aim(p, r, target, mount):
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


def axis_start(pi, ri, pg, rg, mount, distances=(0.5, 0.6, 0.7, 0.8, 0.9)):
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


def place_experiment(points, pi, ri, pg, rg, mount, start, bisections=10):
    """Target pose and initial flange attitude of one experiment: the printed poses if some
    target pose satisfies every view's constraints (`view_slack` ≥ 0) with the printed
    initial attitude; otherwise the smallest re-aiming of the initial attitude (position
    kept) for which one does (bisection on the re-aim angle). The goal pose is kept.

    start: a feasible (target position, target rotation, initial flange attitude) to
    start from. Returns a dict: target position `p` and rotation `r`, initial attitude
    `ri`, re-aim angle `ang` (deg), worst slack `slack` (px)."""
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


def relative(ci, rci, cg, rcg):
    """Initial-to-goal camera motion: rotation and translation in the initial frame."""
    return mm(tr(rci), rcg), mv(tr(rci), sub(cg, ci))


def task_distance(pi, ri_thesis, ri, pg, rg, mount):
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



# ---------------------------------------------------------------------------------------
# The hand-eye transform: one mount for a set of tasks, the least total re-aiming.
# ---------------------------------------------------------------------------------------


def circumradius(points):
    """Radius of the target about its origin, with the dots (m)."""
    return max(math.sqrt(dot(q, q)) for q in points) + DOT_RADIUS_M


def reaim_estimate(tasks, mount, radius_m, image=IMAGE, grid=(17, 13, 10)):
    """Per task, an estimate of the smallest re-aim (deg) of the initial attitude for
    which a target (a disc of radius radius_m about its centre, dots included) fits both
    views: over a grid of target centres inside the goal view (the disc inside the image
    with SPARE_PX to spare, depths in DEPTH_RANGE_M), the smallest angle between the
    initial camera's line of sight to the centre and the image region the disc fits in,
    among the centres at an initial depth in DEPTH_RANGE_M whose two lines of sight are
    within 2·MAX_OBLIQUITY_DEG (a target facing both). It is conservative (the disc
    holds the target whatever its roll and obliquity) and ignores the auxiliary view.

    tasks: list of (initial E position, initial E rotation, goal E position, goal E rotation).
    mount: (R_c^e, t_c^e). Returns a list of angles (deg)."""
    import numpy as np
    fx, fy, cx, cy = image["fx"], image["fy"], image["cx"], image["cy"]
    w, h = image["width"], image["height"]
    lo_z, hi_z = DEPTH_RANGE_M
    u, v, z = np.meshgrid(np.linspace(0, w, grid[0]), np.linspace(0, h, grid[1]),
                          np.linspace(lo_z, hi_z, grid[2]), indexing="ij")
    u, v, z = u.ravel(), v.ravel(), z.ravel()
    m = SPARE_PX + fx * radius_m / z
    ok = (u >= m) & (u <= w - m) & (v >= m) & (v <= h - m)
    u, v, z = u[ok], v[ok], z[ok]
    in_goal = np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z])
    r_m, t_m = np.array(mount[0]), np.array(mount[1])
    cos_max = math.cos(math.radians(2 * MAX_OBLIQUITY_DEG))
    out = []
    for pi, ri, pg, rg in tasks:
        ri, rg = np.array(ri), np.array(rg)
        ci, rci = np.array(pi) + ri @ t_m, ri @ r_m
        cg, rcg = np.array(pg) + rg @ t_m, rg @ r_m
        centres = cg[:, None] + rcg @ in_goal
        x, y, zi = rci.T @ (centres - ci[:, None])
        zp = np.maximum(zi, 1e-3)
        mi = SPARE_PX + fx * radius_m / zp
        ax, ay = np.arctan2(x, zp), np.arctan2(y, zp)
        dx = np.maximum(0, np.maximum(np.arctan((mi - cx) / fx) - ax, ax - np.arctan((w - mi - cx) / fx)))
        dy = np.maximum(0, np.maximum(np.arctan((mi - cy) / fy) - ay, ay - np.arctan((h - mi - cy) / fy)))
        ang = np.degrees(np.hypot(dx, dy))
        behind = np.degrees(np.arccos(np.clip(zi / np.linalg.norm([x, y, zi], axis=0), -1, 1)))
        ang = np.where(zi > 0.05, ang, behind)
        vi, vg = ci[:, None] - centres, cg[:, None] - centres
        cos = (vi * vg).sum(0) / np.linalg.norm(vi, axis=0) / np.linalg.norm(vg, axis=0)
        feasible = (zi >= lo_z) & (zi <= hi_z) & (cos >= cos_max)
        out.append(float(np.where(feasible, ang, ang + 180.0).min()))
    return out


def mount_about(body_centre, body_depth_m, r):
    """The hand-eye transform of a camera whose body (a box of depth body_depth_m behind
    the optical centre, along −z of the camera) is centred at body_centre in E, turned
    by r: (r, t_c^e)."""
    return r, add(body_centre, mv(r, [0.0, 0.0, body_depth_m / 2]))


def choose_mount(tasks, radius_m, body_centre, body_depth_m, directions=400, rolls=12, keep=3):
    """The mount (R_c^e, t_c^e) for all the tasks that minimizes the total of
    `reaim_estimate` (ties: the first found): every optical axis of a Fibonacci sphere of
    `directions` points and `rolls` rolls about it, then Nelder–Mead on the rotation
    vector from the `keep` best. The camera body turns about body_centre
    (`mount_about`), so that its position is one choice made once. Returns (mount,
    total estimate in deg, per-task estimates)."""
    def total(r):
        return sum(reaim_estimate(tasks, mount_about(body_centre, body_depth_m, r), radius_m))

    grid = []
    for k in range(directions):
        zc = math.acos(1 - 2 * (k + 0.5) / directions)
        az = math.pi * (1 + 5 ** 0.5) * (k + 0.5)
        d = [math.cos(az) * math.sin(zc), math.sin(az) * math.sin(zc), math.cos(zc)]
        ref = [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0]
        x0 = norm(cross(ref, d))
        for j in range(rolls):
            a = 2 * math.pi * j / rolls
            xc = add(scale(x0, math.cos(a)), scale(cross(d, x0), math.sin(a)))
            r = from_cols(xc, cross(d, xc), d)
            grid.append((total(r), k, j, r))
    grid.sort(key=lambda g: (g[0], g[1], g[2]))
    best = None
    for cost, _, _, r0 in grid[:keep]:
        w, c = nelder_mead(lambda w: total(mm(rotvec(w), r0)), [0.0, 0.0, 0.0], [0.1, 0.1, 0.1], iters=200)
        if best is None or c < best[0] - 1e-9:
            best = (c, mm(rotvec(w), r0))
    mount = mount_about(body_centre, body_depth_m, best[1])
    return mount, best[0], reaim_estimate(tasks, mount, radius_m)
