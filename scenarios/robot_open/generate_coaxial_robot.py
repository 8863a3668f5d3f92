#!/usr/bin/env python3
"""Writes scenarios/robot_coaxial_*.toml, the robot variants of the four coaxial-target
scenarios of thesis §6.1.2 (pure Python).

Each variant keeps its free-camera scenario's camera, target, noise, planner, control
and depth settings and its two camera poses *relative to the target*; the bottle stands
on a table in front of the KR 16-2 and the camera poses become end-effector (flange)
poses E in W through the hand-eye transform of assets/robots/kr16.urdf (frames as in
docs/results.md, "Frames of §6.2"):

  target T  at TARGET_POSITION in W, its axis vertical, turned TARGET_YAW_DEG about z so
            that the arm reaches both views from the front (the bisector of the two
            camera azimuths about the bottle points at the base);
  camera C  the free-camera file's pose T → C (ZYZ, §6.1.1), both views rolled about
            their optical axes by one angle (their difference kept: it keeps the pair
            away from the rank-4 orbit of §5.1.2.2) that turns both flange normals
            (x of E = x of C) furthest down, so the wrist stays inside its limits;
  flange E  E = C · (E → C)⁻¹ with R_c^e = I, t_c^e = (0.04, 0, 0.07) m.

Run from the repository root: python3 scenarios/robot_open/generate_coaxial_robot.py
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from generate_robot_scenarios import R_EC, T_EC, add, fmt, mm, mv, rz, ry, sub, to_rpy, tr  # noqa: E402

TARGET_POSITION = [-1.3, 0.0, 0.3]
VARIANTS = ["coaxial_axis_target", "coaxial_axis_instantaneous", "coaxial_offline_noise",
            "coaxial_online_noise", "coaxial_rendered"]


def zyz(a, b, c):
    d = math.radians
    return mm(rz(d(a)), mm(ry(d(b)), rz(d(c))))


def pose_block(text, name):
    """(position, angles) of `[poses.<name>]` in a scenario's text."""
    lines = text.split("\n")
    start = next(i for i, l in enumerate(lines) if l.startswith(f"[poses.{name}]"))
    vals = {}
    for l in lines[start + 1:start + 4]:
        k, v = [x.strip() for x in l.split("=", 1)]
        vals[k] = v
    assert vals["euler"] == '"zyz"', vals
    parse = lambda v: [float(x) for x in v.strip("[]").split(",")]
    return parse(vals["position_m"]), parse(vals["angles_deg"])


def azimuth(p):
    return math.degrees(math.atan2(p[1], p[0]))


def rpy_block(table, p, r):
    return f"[{table}]\nposition_m = {fmt(p)}\neuler = \"rpy\"\nangles_deg = {fmt(to_rpy(r))}\n"


def write(stem):
    text = open(f"scenarios/{stem}.toml").read()
    pi, ai = pose_block(text, "initial")
    pg, ag = pose_block(text, "goal")
    # Turn T so that the bisector of the two camera azimuths points at the base (+x in W
    # from a target at negative x).
    bisector = 0.5 * (azimuth(pi) + azimuth(pg))
    yaw = -bisector
    r_wt = rz(math.radians(yaw))

    # One roll Δ about the optical axis is added to both views (the free-camera rolls
    # keep their difference, which keeps the two views away from the rank-4 orbit of
    # §5.1.2.2): the one that turns both flange normals (x of E = x of C) furthest down.
    def x_down(angles, roll):
        a, b, c = angles
        return mm(r_wt, zyz(a, b, c + roll))[2][0]

    roll = min(range(-180, 180), key=lambda d: max(x_down(ai, d), x_down(ag, d)))

    def flange(p_tc, angles):
        a, b, c = angles
        r_wc = mm(r_wt, zyz(a, b, c + roll))
        p_wc = add(TARGET_POSITION, mv(r_wt, p_tc))
        r_we = mm(r_wc, tr(R_EC))
        return sub(p_wc, mv(r_we, T_EC)), r_we

    fi, ri = flange(pi, ai)
    fg, rg = flange(pg, ag)
    out = []
    skip = 0
    for line in text.split("\n"):
        if skip:
            skip -= 1
            continue
        if line.startswith("name = "):
            out.append(f'name = "robot_{stem}"')
        elif line.startswith("description = "):
            desc = line[len("description = \""):-1].replace("free camera", "KR 16-2 arm (rapier)")
            out.append(f'description = "{desc}"')
        elif line.startswith('platform = '):
            out.append('platform = "robot"')
        elif line.startswith("[poses.initial]"):
            out.append(rpy_block("poses.initial", fi, ri).rstrip())
            skip = 3
        elif line.startswith("[poses.goal]"):
            out.append(rpy_block("poses.goal", fg, rg).rstrip())
            skip = 3
        elif line.startswith("[sensing]"):
            out.append("[target.pose_in_world]   # the bottle on a table in front of the arm")
            out.append(f"position_m = {fmt(TARGET_POSITION)}")
            out.append('euler = "rpy"')
            out.append(f"angles_deg = {fmt([yaw, 0.0, 0.0])}")
            out.append("")
            out.append('[robot]\nurdf = "../assets/robots/kr16.urdf"\nbase_link = "world"\n'
                       'tip_link = "flange"\ncamera_link = "camera_link"\n')
            out.append(line)
        elif line.startswith("[expect]") and "noise" in stem:
            out.append(line)
            out.append("# Thesis §6.1.2.2 at σ = 0.2 px: 3.6 % of the displacement in translation and 1.8 % in")
            out.append("# rotation (1.22 m, 149°: 44 mm, 2.7°). The arm's own views differ from the free")
            out.append("# camera's, and with them the noise's effect on K̂.")
            out.append("translation_norm_mm = 45.0")
            out.append("rotation_angle_deg = 3.0")
            skip = 2
        elif stem == "coaxial_offline_noise" and line.startswith(("# The noisy goal", "# a few hundredths")):
            continue
        elif line.startswith("image_rms_px = 0.1") and stem == "coaxial_offline_noise":
            out.append("# The noisy goal quadrangle is not exactly an image of the quadrangle; on the arm's")
            out.append("# views the loop's equilibrium (zero twist, L⁺e = 0) lies 0.3–0.4 px from it (seed 1).")
            out.append("image_rms_px = 0.5")
        elif line.startswith("image_rms_px = 0.05") and stem == "coaxial_rendered":
            out.append("image_rms_px = 0.1   # the arm's f32 physics adds its jitter to the rendered one")
        elif line.startswith("image_rms_px = 1e-4"):
            out.append("image_rms_px = 0.05   # f32 physics leaves ~1e-2 px of jitter")
        else:
            out.append(line)
    header = [
        f"# Robot variant of scenarios/{stem}.toml (thesis §6.1.2 on the KR 16-2), generated by",
        "# scenarios/robot_open/generate_coaxial_robot.py: the same camera centres and optical axes relative to",
        f"# the bottle, which stands at {TARGET_POSITION} m in W turned {yaw:.2f}° about z, both",
        f"# cameras rolled by {roll:+.0f}° about their optical axes (flange normals down); the poses",
        "# below are the flange poses E in W (RPY = Rz(φ)Ry(θ)Rx(ψ), degrees) through the",
        "# hand-eye transform of assets/robots/kr16.urdf.",
    ]
    body = "\n".join(out)
    with open(f"scenarios/robot_{stem}.toml", "w") as f:
        f.write("\n".join(header) + "\n" + body)
    print(f"robot_{stem}: yaw {yaw:.2f}°, roll {roll:+.0f}°, flange initial {fmt(fi)}, goal {fmt(fg)}")


def main():
    for stem in VARIANTS:
        write(stem)


if __name__ == "__main__":
    main()
