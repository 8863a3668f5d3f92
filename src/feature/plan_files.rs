//! What `servocell plan` writes for every target kind: the planned image trajectories
//! (pixels and normalized, with their exact velocities), the planned scaled camera path,
//! and `fov.json` (the front-end's field-of-view prediction and why its plan was
//! chosen); planar targets add the trajectories of every helix variant.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::Reference;

/// Time samples written per trajectory.
pub const PLAN_SAMPLES: usize = 601;

fn sample_times(reference: &Reference) -> impl Iterator<Item = f64> {
    let tf = reference.duration();
    (0..PLAN_SAMPLES).map(move |i| tf * i as f64 / (PLAN_SAMPLES - 1) as f64)
}

/// `t_s, s, point, u_px, v_px, x, y, xdot, ydot, depth_ratio` per point and sample
/// (pixels by the controller's camera model).
pub fn write_image_trajectories(path: &Path, reference: &Reference) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "t_s,s,point,u_px,v_px,x,y,xdot_per_s,ydot_per_s,depth_ratio"
    )?;
    for t in sample_times(reference) {
        let (m, md, s) = reference.at(t);
        let p = reference.pixels(&m);
        let dr = reference.depth_ratios(t);
        for j in 0..m.len() {
            writeln!(
                f,
                "{t:.6},{s:.9},{j},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9},{:.9}",
                p[j].x, p[j].y, m[j].x, m[j].y, md[j].x, md[j].y, dr[j]
            )?;
        }
    }
    f.flush()
}

/// `t_s, s, x, y, z` (origin of the planned camera in `C_i`, units of `d_i`) and the
/// planned orientation `R_d(s)` as a quaternion `qw, qx, qy, qz`.
pub fn write_camera_path(path: &Path, reference: &Reference) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "t_s,s,x_scaled,y_scaled,z_scaled,qw,qx,qy,qz")?;
    for t in sample_times(reference) {
        let s = reference.progress(t);
        let pose = reference.scaled_pose(s);
        let (p, q) = (pose.translation.vector, pose.rotation);
        writeln!(
            f,
            "{t:.6},{s:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}",
            p.x, p.y, p.z, q.w, q.i, q.j, q.k
        )?;
    }
    f.flush()
}

/// `trajectories.csv`, `camera_path.csv` and `fov.json` (`fov`, pretty-printed).
pub fn write_common(
    dir: &Path,
    reference: &Reference,
    fov: &impl Serialize,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_image_trajectories(&dir.join("trajectories.csv"), reference)?;
    write_camera_path(&dir.join("camera_path.csv"), reference)?;
    let text = serde_json::to_string_pretty(fov).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("fov.json"), text + "\n")
}
