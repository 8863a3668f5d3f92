//! Per-step record of a run and its CSV form (`trace.csv`).

use std::io::Write;
use std::path::Path;

use crate::outcome::StepRecord;

/// Write the trace: `t, s, u_j, v_j, ud_j, vd_j, vx..wz, zhat_j, z_j, x, y, z, qw, qx, qy, qz`.
pub fn write_trace_csv(path: &Path, trace: &[StepRecord]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path)?);
    let n = trace.first().map(|r| r.measured_px.len()).unwrap_or(0);
    let mut header = vec!["t_s".to_owned(), "s".to_owned()];
    for j in 0..n {
        header.extend([
            format!("u{j}_px"),
            format!("v{j}_px"),
            format!("ud{j}_px"),
            format!("vd{j}_px"),
        ]);
    }
    header.extend(["vx", "vy", "vz", "wx", "wy", "wz"].map(String::from));
    for j in 0..n {
        header.extend([format!("zhat{j}_m"), format!("z{j}_m")]);
    }
    header.extend(
        [
            "cam_x_m", "cam_y_m", "cam_z_m", "cam_qw", "cam_qx", "cam_qy", "cam_qz",
        ]
        .map(String::from),
    );
    // Robot runs: the joint columns, empty in the rows without a joint sample (the
    // first, taken before the arm moved).
    // `q, qref, qd, qdref, tau, qerr` of each joint and `sigma_min`.
    let dof = trace
        .iter()
        .find_map(|r| r.joints.as_ref())
        .map(|j| j.q.len());
    let robot = dof.is_some();
    let dof = dof.unwrap_or(0);
    let joint_columns = 6 * dof + 1;
    if robot {
        for name in ["q", "qref", "qd", "qdref", "tau", "qerr"] {
            header.extend((1..=dof).map(|i| format!("{name}{i}")));
        }
        header.push("sigma_min".into());
    }
    writeln!(f, "{}", header.join(","))?;
    for r in trace {
        let mut row = vec![r.time_s, r.s];
        for j in 0..n {
            row.extend([
                r.measured_px[j][0],
                r.measured_px[j][1],
                r.planned_px[j][0],
                r.planned_px[j][1],
            ]);
        }
        row.extend(r.twist.iter());
        for j in 0..n {
            row.extend([r.depth_estimates[j], r.depth_true[j]]);
        }
        let t = r.target_from_camera.translation.vector;
        let q = r.target_from_camera.rotation;
        row.extend([t.x, t.y, t.z, q.w, q.i, q.j, q.k]);
        if let Some(j) = r.joints.as_ref().filter(|_| robot) {
            for v in [
                &j.q,
                &j.q_ref,
                &j.qd,
                &j.qd_ref,
                &j.torque,
                &j.tracking_error,
            ] {
                row.extend(v);
            }
            row.push(j.sigma_min);
        }
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                f.write_all(b",")?;
            }
            write!(f, "{v:.9e}")?;
        }
        if robot && r.joints.is_none() {
            f.write_all(",".repeat(joint_columns).as_bytes())?;
        }
        f.write_all(b"\n")?;
    }
    f.flush()
}
