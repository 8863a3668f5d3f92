//! What `servocell plan` writes: the planned image trajectories (pixels and normalized)
//! of the chosen variant and of every other variant, the planned scaled camera path and
//! the field-of-view report of every variant.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::geometry::Camera;
use crate::offline::OfflineTask;
use crate::planning::{FovReport, HelixVariant, ImagePlan, PlanChoice, ReferencePath};

/// Time samples written per trajectory.
pub const PLAN_SAMPLES: usize = 601;

#[derive(Serialize)]
struct FovFile<'a> {
    chosen: &'a str,
    requested: String,
    reason: &'a str,
    variants: &'a [FovReport],
}

/// Write `trajectories.csv`, `variants/<name>.csv`, `camera_path.csv`, `fov.json`.
pub fn write_plan(
    dir: &Path,
    task: &OfflineTask,
    choice: &PlanChoice,
    camera: &Camera,
    requested: String,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir.join("variants"))?;
    write_image_trajectories(&dir.join("trajectories.csv"), &choice.plan, camera)?;
    let sol = &task.reconstruction.solution;
    for v in HelixVariant::ALL {
        let path = ReferencePath::new(
            &sol.rotation_initial_from_goal(),
            &sol.ts_initial_from_goal(),
            &sol.normal_initial,
            v,
        );
        let plan = ImagePlan::new(path, choice.plan.time_law, &task.initial_normalized);
        write_image_trajectories(
            &dir.join("variants").join(format!("{}.csv", v.name())),
            &plan,
            camera,
        )?;
    }
    write_camera_path(&dir.join("camera_path.csv"), &choice.plan)?;
    let fov = FovFile {
        chosen: choice.chosen().variant.name(),
        requested,
        reason: &choice.reason,
        variants: &choice.reports,
    };
    let text = serde_json::to_string_pretty(&fov).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("fov.json"), text + "\n")
}

fn sample_times(plan: &ImagePlan) -> impl Iterator<Item = f64> + '_ {
    let tf = plan.duration();
    (0..PLAN_SAMPLES).map(move |i| tf * i as f64 / (PLAN_SAMPLES - 1) as f64)
}

/// `t_s, s, point, u_px, v_px, x, y, xdot, ydot` per point and sample.
fn write_image_trajectories(path: &Path, plan: &ImagePlan, camera: &Camera) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "t_s,s,point,u_px,v_px,x,y,xdot_per_s,ydot_per_s,depth_ratio"
    )?;
    for t in sample_times(plan) {
        let s = plan.time_law.s(t);
        let m = plan.features(t);
        let md = plan.feature_velocities(t);
        let dr = plan.depth_ratios(t);
        for j in 0..m.len() {
            let p = camera.normalized_to_pixel(m[j]);
            writeln!(
                f,
                "{t:.6},{s:.9},{j},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9},{:.9}",
                p.x, p.y, m[j].x, m[j].y, md[j].x, md[j].y, dr[j]
            )?;
        }
    }
    f.flush()
}

/// `t_s, s, x, y, z` (origin of the planned camera in `C_i`, units of `d_i`) and the
/// planned orientation `R_d(s)` as a quaternion `qw, qx, qy, qz`.
fn write_camera_path(path: &Path, plan: &ImagePlan) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "t_s,s,x_scaled,y_scaled,z_scaled,qw,qx,qy,qz")?;
    for t in sample_times(plan) {
        let s = plan.time_law.s(t);
        let pose = plan.path.scaled_pose(s);
        let (p, q) = (pose.translation.vector, pose.rotation);
        writeln!(
            f,
            "{t:.6},{s:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}",
            p.x, p.y, p.z, q.w, q.i, q.j, q.k
        )?;
    }
    f.flush()
}
