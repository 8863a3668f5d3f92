#!/usr/bin/env python3
"""Writes scenarios/robot_*.toml from the end-effector poses of thesis §6.2 (pure
Python; numpy for the choice of the camera mount).

Frames (docs/results.md, "Frames of §6.2"):
  W  the thesis' ground frame: the arm's base turned 180° about z (URDF link `world`);
  E  KUKA's FLANGE frame, x out of the flange (URDF link `flange`);
  C  the camera's optical frame, `[robot] camera_mount` (the thesis prints no hand-eye
     transform): the one mount for every task of §6.2.1–§6.2.4 (TASKS, with §6.2.3's)
     that minimizes their total re-aim estimate (placement.choose_mount), its body
     turning about BODY_CENTRE. The URDF's `camera_link` (R_c^e = I, t_c^e = (0.04, 0,
     0.07) m) serves the other generators and the `plan_infeasible` fixture.
RPY = Rz(phi) Ry(theta) Rx(psi), degrees, as in the thesis' tables.

Target placement (docs/results.md, "Target placement and lost numbers"; placement.py):
the thesis does not say where its target was, so each experiment gets its own pose of
the 0.09 m square, as a real set-up would: `place_experiment` searches the target's
position and orientation for which the printed initial, goal and auxiliary views all
see every dot wholly inside the image with SPARE_PX to spare, at a depth inside
DEPTH_RANGE_M, the target facing each camera (its normal within MAX_OBLIQUITY_DEG of the
line to it). The target need not be on any optical axis. Where no pose satisfies the
printed views, the initial attitude is re-aimed by the smallest rotation (position kept;
bisection on the angle) for which one does; the goal pose is kept. Where a printed pose
cannot start on the arm, the search starts from a larger re-aim (MIN_REAIM_DEG, with
its figures in MIN_REAIM_WHY). The auxiliary view is the goal view turned AUX_DEG about
the target towards its normal. Each file states the mount, the re-aim angle and the
distance of its task (initial-to-goal camera motion) to the thesis'. §6.2.3's natural
targets take the same placement (`solve(init, goal, points=...)`; the rows printed last,
with the square standing in).

Experiments I and V use the goal t_y = -0.6 instead of the printed +0.6 (GOAL_Y_NOTE);
experiment I as printed is written to tests/data/ as the test of the joint-space plan
check (`plan_infeasible`; without the check the run ends `joint_limit`), with the URDF's
camera and the target on the goal camera's optical axis (`solve_axis`).

Run from the repository root: python3 scenarios/robot_open/generate_robot_scenarios.py
(about 3 min of CPU; prints the mount and the tables of docs/results.md, "Frames of
§6.2" and "Target placement and lost numbers"); scenario names as arguments write only
those.
"""
import math
import sys

from placement import (AUX_DEG, DEPTH_RANGE_M, DOT_RADIUS_M, IMAGE, MAX_OBLIQUITY_DEG,  # noqa: F401
                       SPARE_PX, add, angle_between, aux_turn, axis_angle, axis_start, choose_mount,
                       circumradius, col, cross, dot, from_cols, log_rot, mm, mv, norm,
                       place_experiment, reaim_estimate, rot_angle, rotvec, rpy, rx, ry, rz, scale,
                       sub, task_distance, task_views, to_rpy, tr, view_figures)
import placement

# The camera of the URDF (assets/robots/kr16.urdf, joint `tool0-camera`), used by the
# other generators: R_c^e = I, t_c^e = (0.04, 0, 0.07) m in E.
R_EC = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
T_EC = [0.04, 0.0, 0.07]


def camera(p, r, mount=None):
    """Camera centre and rotation in W of the flange pose (p, r); mount: (R_c^e, t_c^e),
    default the URDF's `camera_link`."""
    return placement.camera(p, r, mount or (R_EC, T_EC))


SQUARE = [[-0.045, -0.045, 0.0], [0.045, -0.045, 0.0], [0.045, 0.045, 0.0], [-0.045, 0.045, 0.0]]

# The camera of the §6.2 scenarios (`[robot] camera_mount`): its body (the plan check's
# 6 x 5 x 7 cm box behind the optical centre, `robot.camera_body_m`) centred at
# BODY_CENTRE in E, 6 cm out along the flange normal, so that no turn of it reaches into
# the flange (x of E <= 0), and turned by the rotation `choose_mount` finds for all the
# thesis' tasks (`mount`).
BODY_CENTRE = [0.06, 0.0, 0.035]
BODY_DEPTH_M = 0.07
_MOUNT = []


def mount():
    """The §6.2 mount (R_c^e, t_c^e), chosen once (about 30 s of CPU): `choose_mount`
    over every task of §6.2.1–§6.2.4 (TASKS)."""
    if not _MOUNT:
        m, total, per_task = choose_mount([task_poses(*t[1:]) for t in TASKS], circumradius(SQUARE),
                                          BODY_CENTRE, BODY_DEPTH_M)
        _MOUNT[:] = [m, total, per_task]
    return _MOUNT[0]


def task_poses(init, goal):
    """(initial E position, rotation, goal E position, rotation) of printed poses."""
    return list(init[0]), rpy(*init[1]), list(goal[0]), rpy(*goal[1])


_CACHE = {}


def solve(init, goal, min_reaim=0.0, points=None):
    """Placement of one task (init, goal: printed flange position and RPY) with the §6.2
    mount, cached. min_reaim (deg): the initial attitude is first turned by this angle
    towards the axis start's (for a printed pose the run cannot start from,
    MIN_REAIM_DEG). points: the target (default SQUARE)."""
    mount_ = mount()
    points = points or SQUARE
    key = (repr(init), repr(goal), min_reaim, repr(points))
    if key not in _CACHE:
        pi, ri = list(init[0]), rpy(*init[1])
        pg, rg = list(goal[0]), rpy(*goal[1])
        target, rt, ra, axis_ang = axis_start(pi, ri, pg, rg, mount_)
        rf = ri
        if min_reaim > 0.0:
            w = log_rot(mm(ra, tr(ri)))
            rf = mm(rotvec(scale(w, math.radians(min_reaim) / math.sqrt(dot(w, w)))), ri)
        g = place_experiment(points, pi, rf, pg, rg, mount_, start=(target, rt, ra))
        g["ang"] = rot_angle(mm(g["ri"], tr(ri)))
        views = task_views(pi, ri, pg, rg, mount_)(g["p"], g["r"], [], 0.0)
        views[0] = camera(pi, g["ri"], mount_)
        g["min_reaim"] = min_reaim
        g["views"] = view_figures(points, g["p"], g["r"], views)
        g["task"] = task_distance(pi, ri, g["ri"], pg, rg, mount_)
        g["axis"] = task_distance(pi, ri, ra, pg, rg, mount_)
        g["axis_ang"] = axis_ang
        q = aux_turn(g["p"], g["r"], camera(pg, rg, mount_)[0])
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
# (with the URDF's camera and the target on the goal's optical axis, initial re-aim
# 61.3 -> 33.9 deg for I, 43.6 -> 26.9 deg for V; none with the §6.2 mount): read as a
# lost sign.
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
# Tasks that cannot start from the placement of least re-aiming, and the smallest re-aim
# (deg, towards the axis start, tried in 1° steps) from which they converge, projected
# and rendered. Only exp00: its printed initial flange pose puts A2 at its limit (the
# attitude moves A2 little: 34.51° at a 7° re-aim); with the §6.2 mount every other
# task converges from its placement of least re-aiming.
MIN_REAIM_DEG = {"robot_exp00_no_planning": 8.0}
MIN_REAIM_WHY = {"robot_exp00_no_planning":
                 "as printed, A2 of the initial pose is 34.67°, inside the 0.5° stop tolerance of its 35° "
                 "limit, `joint_limit` at t = 0; with a 0.1° tolerance the move drives A2 to 34.93° at "
                 "t = 0.4 s; re-aims up to 7° leave A2 at 34.51° or more"}
CALIB = [
    (0, (1120.10, 1120.19, 342.05, 199.57)),
    (10, (1008.09, 1008.17, 307.85, 179.61)),
    (20, (896.08, 896.15, 273.64, 159.66)),
    (30, (784.07, 784.13, 239.43, 139.70)),
    (40, (672.06, 672.11, 205.23, 119.74)),
]
# §6.2.3 (natural targets): the printed poses of experiments I and II. They take part in
# the choice of the mount (one camera for every experiment of §6.2); their scenarios
# are for the textured target kind (placement: `natural_placement`).
NATURAL = [
    ("natural_I", ((-0.8, -0.16, 0.45), (-130, 31.5, -5.7)), ((-0.65, -0.55, 0.7), (-68.7, 34.3, 45.8))),
    ("natural_II", ((-0.8, -0.16, 0.62), (-112.9, 29.79, 0)), ((-0.67, -0.5, 0.6), (-68.7, 22.9, 54.4))),
]
# Every task of §6.2 once (name, initial, goal): the mount is chosen for these.
TASKS = ([(e[0], e[3], e[4]) for e in EXPERIMENTS] + [("robot_calib", K_INIT, K_GOAL)] + NATURAL)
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
        why = (f"# camera; searched from the initial attitude turned {g['min_reaim']:.1f}° towards the axis start,\n"
               f"# as the printed pose cannot start on the arm: {MIN_REAIM_WHY[name]}.")
    elif g["ang"] > 0.0:
        why = "# camera. No pose does for the printed views: the initial attitude is re-aimed by the smallest rotation that allows one."
    else:
        why = "# camera. The printed initial, goal and auxiliary views allow one with no re-aiming."
    reaim = why + f"\n# Re-aim of the initial attitude: {g['ang']:.2f}° (thesis initial RPY {list(init[1])});"
    return "\n".join([
        "# Target placement (docs/results.md, \"Target placement and lost numbers\"): the 0.09 m",
        "# square's pose is searched (generator, `place_experiment`) so that every dot is wholly",
        f"# inside the image with ≥ {SPARE_PX:.0f} px to spare, at {DEPTH_RANGE_M[0]}–{DEPTH_RANGE_M[1]} m, "
        f"its normal within {MAX_OBLIQUITY_DEG:.0f}° of each",
        reaim,
        f"# the auxiliary view is the goal view turned {AUX_DEG:.0f}° about the target towards its normal. Dot edge to",
        f"# the image border / obliquity / depth: initial {ei:.0f} px / {oi:.1f}° / {zi:.2f} m, goal",
        f"# {eg:.0f} px / {og:.1f}° / {zg:.2f} m, auxiliary {ea:.0f} px / {oa:.1f}° / {za:.2f} m. The camera is",
        "# `[robot.camera_mount]`, the one mount of every §6.2 file (docs/results.md, \"Frames of §6.2\").",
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
    robot = ("[robot]\nurdf = \"../assets/robots/kr16.urdf\"\nbase_link = \"world\"\n"
             "tip_link = \"flange\"\n").replace("../assets", "../" * folder.count("/") + "../assets")
    if axis:
        out += robot + "camera_link = \"camera_link\"\n\n"
    else:
        r_ce, t_ce = mount()
        out += robot + "\n" + pose("robot.camera_mount", t_ce, r_ce).replace(
            "[robot.camera_mount]", "[robot.camera_mount]   # the §6.2 mount: docs/results.md, \"Frames of §6.2\"") + "\n"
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
    if not axis:
        print_row(name, g)


def solve_axis(init, goal):
    """The axis start as the placement (for the `joint_limit` fixture): the target on the
    goal camera's optical axis, the initial attitude aimed at it, the auxiliary view the
    goal view turned AUX_DEG about the target's x axis."""
    pi, ri = list(init[0]), rpy(*init[1])
    pg, rg = list(goal[0]), rpy(*goal[1])
    target, rt, ra, ang = axis_start(pi, ri, pg, rg, (R_EC, T_EC))
    q = axis_angle(col(rt, 0), math.radians(AUX_DEG))
    cg, rcg = camera(pg, rg)
    return dict(p=target, r=rt, ri=ra, ang=ang, dist=math.sqrt(dot(sub(target, cg), sub(target, cg))),
                pa=add(target, mv(q, sub(pg, target))), ra=mm(q, rg))


ONLY = []  # scenario names: write only these (main: the command line's)


def print_mount():
    """The chosen mount and each task's re-aim estimate with it and with the URDF's camera."""
    r_ce, t_ce = mount()
    _, total, per_task = _MOUNT
    urdf = reaim_estimate([task_poses(*t[1:]) for t in TASKS], (R_EC, T_EC), circumradius(SQUARE))
    print(f"mount: t_c^e = {fmt(t_ce)} m, R_c^e RPY = {fmt(to_rpy(r_ce))} deg, optical axis in E "
          f"{fmt(col(r_ce, 2))} ({angle_between(col(r_ce, 2), [0.0, 0.0, 1.0]):.1f} deg from z of E)")
    print(f"re-aim estimate, total: {total:.1f} deg (the URDF's camera_link: {sum(urdf):.1f} deg)")
    print("| task | estimate, URDF camera (deg) | estimate, §6.2 mount (deg) |")
    print("|---|---|---|")
    for (name, _, _), a, b in zip(TASKS, urdf, per_task):
        print(f"| {name} | {a:.1f} | {b:.1f} |")


def natural_placement():
    """§6.2.3's tasks with the 0.09 m square standing in for the natural target: the
    rows of the table for the placement the textured scenarios are to use (`solve` with
    their own points)."""
    for name, init, goal in NATURAL:
        g = solve(init, goal)
        print_row(name, g)


def print_row(name, g):
    t, a = g["task"], g["axis"]
    print(f"| {name} | {g['axis_ang']:.1f} | {g['ang']:.1f} | {a['rot']:.1f} / {t['rot']:.1f} / "
          f"{t['rot_thesis']:.1f} | {a['tr']:.3f} / {t['tr']:.3f} / {t['tr_thesis']:.3f} | "
          f"{t['d_rot']:.1f}, {1000 * t['d_tr']:.0f} | {g['slack']:.1f} |")


def main():
    ONLY[:] = sys.argv[1:]
    print_mount()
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
    if not ONLY:
        natural_placement()


if __name__ == "__main__":
    main()
