#!/usr/bin/env python3
"""The arm's physics in servocell (rapier) and in MuJoCo, side by side.

The same URDF, the same move and the same joint loop in both: `servocell bench physics
SCENARIO --json` runs the workload and says what it was (joints, start and end
configurations, armature, PD gains, rates); this script replays it in MuJoCo (the URDF
loaded by MuJoCo's own importer, timestep 1 / physics_rate_hz, the PD with gravity and
Coriolis compensation from `qfrc_bias` at pd_rate_hz, torques held in between,
contacts off as servocell's arm has none), in
alternating runs, and prints the time per control step of each and their ratio.

    python3 -m pip install mujoco
    cargo build --release
    python3 bench/physics_vs_mujoco.py scenarios/robot_exp02.toml --runs 5

The MuJoCo side is driven from Python (one `mj_step` call per physics step): its times
include that call's overhead, as a Python user's loop does.
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np


def servocell_run(binary, scenario, steps, repeat):
    out = subprocess.run(
        [binary, "bench", "physics", scenario, "--steps", str(steps), "--repeat", str(repeat), "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out)


def quintic(t, duration):
    """s(t) and ds/dt of the quintic time law (thesis (4.44)), 0 → 1 over `duration`."""
    if t >= duration:
        return 1.0, 0.0
    x = t / duration
    return 10 * x**3 - 15 * x**4 + 6 * x**5, (30 * x**2 - 60 * x**3 + 30 * x**4) / duration


def mujoco_model(work):
    model = mujoco.MjModel.from_xml_path(work["urdf"])
    model.opt.timestep = 1.0 / work["physics_rate_hz"]
    model.opt.gravity[:] = (0.0, 0.0, -9.81)
    # servocell's arm has no contacts (self-contacts off): neither has MuJoCo's.
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    dofs = []
    for k, name in enumerate(work["joints"]):
        j = model.joint(name)
        dofs.append((int(j.qposadr[0]), int(j.dofadr[0])))
        model.dof_armature[j.dofadr[0]] = work["armature"][k]
        model.dof_damping[j.dofadr[0]] = 0.0
    return model, dofs


def mujoco_run(work, model, dofs):
    """Seconds per control step, and the PD's largest |q_ref − q| per joint (deg)."""
    data = mujoco.MjData(model)
    qa = np.array([a for a, _ in dofs])
    va = np.array([b for _, b in dofs])
    q0, q1 = np.array(work["q_start"]), np.array(work["q_end"])
    kp, kd, effort = (np.array(work[k]) for k in ("kp", "kd", "effort"))
    data.qpos[qa] = q0
    mujoco.mj_forward(model, data)
    dt = 1.0 / work["control_rate_hz"]
    h = model.opt.timestep
    per_pd = max(1, round(work["physics_rate_hz"] / work["pd_rate_hz"]))
    steps, move = work["steps"], work["move_s"]
    times, worst, taken = [], np.zeros(len(dofs)), 0
    for i in range(steps):
        sa, _ = quintic(i * dt, move)
        sb, _ = quintic((i + 1) * dt, move)
        q_ref = q0 + (q1 - q0) * sa
        rate = (q1 - q0) * (sb - sa) / dt
        due = round((i + 1) * dt * work["physics_rate_hz"])
        start = time.perf_counter()
        while taken < due:
            if taken % per_pd == 0:
                q, qd = data.qpos[qa], data.qvel[va]
                tau = kp * (q_ref - q) + kd * (rate - qd) + data.qfrc_bias[va]
                data.qfrc_applied[va] = np.clip(tau, -effort, effort)
                worst = np.maximum(worst, np.abs(q_ref - q))
            mujoco.mj_step(model, data)
            q_ref = q_ref + rate * h
            taken += 1
        times.append(time.perf_counter() - start)
    return times, np.degrees(worst)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario")
    p.add_argument("--servocell", default="target/release/servocell")
    p.add_argument("--steps", type=int, default=651)
    p.add_argument("--runs", type=int, default=5, help="alternating runs of each")
    a = p.parse_args()
    if not Path(a.servocell).exists():
        sys.exit(f"{a.servocell}: no such binary (cargo build --release, or --servocell PATH)")
    work = servocell_run(a.servocell, a.scenario, a.steps, 1)
    model, dofs = mujoco_model(work)
    ours_min, ours_med, theirs = [], [], []
    for _ in range(a.runs):
        w = servocell_run(a.servocell, a.scenario, a.steps, 1)
        ours_min.append(w["min_ms"])
        ours_med.append(w["median_ms"])
        t, worst = mujoco_run(work, model, dofs)
        theirs.append((1e3 * min(t), 1e3 * statistics.median(t)))
    m_min = min(x for x, _ in theirs)
    m_med = statistics.median(x for _, x in theirs)
    s_min, s_med = min(ours_min), statistics.median(ours_med)
    print(f"{work['scenario']}: {work['steps']} control steps at {work['control_rate_hz']:g} Hz, "
          f"physics at {work['physics_rate_hz']:g} Hz, PD at {work['pd_rate_hz']:g} Hz; {a.runs} alternating runs")
    print(f"  servocell (rapier): {s_min:.4f} ms min, {s_med:.4f} ms median per control step")
    print(f"  MuJoCo {mujoco.__version__}:        {m_min:.4f} ms min, {m_med:.4f} ms median per control step")
    print(f"  ratio servocell / MuJoCo: {s_min / m_min:.2f} (min), {s_med / m_med:.2f} (median)")
    print("  PD tracking, largest |q_ref − q| (deg): servocell "
          + " ".join(f"{x:.3f}" for x in w["max_error_deg"])
          + "; MuJoCo " + " ".join(f"{x:.3f}" for x in worst))


if __name__ == "__main__":
    main()
