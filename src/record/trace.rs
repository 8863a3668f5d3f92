//! `trace.csv`, one row per control step, written as the run goes ([`TraceRecorder`]):
//! the rows are handed to the OS on the [`FlushSchedule`] (about every second), so a
//! run killed without warning leaves every row up to its last flush (and at most one
//! partial line after them).

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::observe::{RunContext, RunObserver, StepExtras};
use crate::outcome::{StepRecord, Summary};
use crate::output_file::OutputFile;

use super::flush::FlushSchedule;
use super::RecordError;

/// The columns: `t, s, u_j, v_j, ud_j, vd_j, vx..wz, zhat_j, z_j, x, y, z, qw, qx, qy,
/// qz`, and on a robot `q, qref, qd, qdref, tau, qerr` of each of `dof` joints and
/// `sigma_min`.
fn header(points: usize, dof: Option<usize>) -> String {
    let mut header = vec!["t_s".to_owned(), "s".to_owned()];
    for j in 0..points {
        header.extend([
            format!("u{j}_px"),
            format!("v{j}_px"),
            format!("ud{j}_px"),
            format!("vd{j}_px"),
        ]);
    }
    header.extend(["vx", "vy", "vz", "wx", "wy", "wz"].map(String::from));
    for j in 0..points {
        header.extend([format!("zhat{j}_m"), format!("z{j}_m")]);
    }
    header.extend(
        [
            "cam_x_m", "cam_y_m", "cam_z_m", "cam_qw", "cam_qx", "cam_qy", "cam_qz",
        ]
        .map(String::from),
    );
    if let Some(dof) = dof {
        for name in ["q", "qref", "qd", "qdref", "tau", "qerr"] {
            header.extend((1..=dof).map(|i| format!("{name}{i}")));
        }
        header.push("sigma_min".into());
    }
    header.join(",")
}

/// One row; the joint cells are empty in a robot run's rows without a joint sample
/// (the first, taken before the arm moved).
fn write_row(
    f: &mut dyn Write,
    r: &StepRecord,
    points: usize,
    dof: Option<usize>,
) -> std::io::Result<()> {
    let mut row = vec![r.time_s, r.s];
    for j in 0..points {
        row.extend([
            r.measured_px[j][0],
            r.measured_px[j][1],
            r.planned_px[j][0],
            r.planned_px[j][1],
        ]);
    }
    row.extend(r.twist.iter());
    for j in 0..points {
        row.extend([r.depth_estimates[j], r.depth_true[j]]);
    }
    let t = r.target_from_camera.translation.vector;
    let q = r.target_from_camera.rotation;
    row.extend([t.x, t.y, t.z, q.w, q.i, q.j, q.k]);
    if let Some(j) = r.joints.as_ref().filter(|_| dof.is_some()) {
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
    if let (Some(dof), None) = (dof, &r.joints) {
        f.write_all(",".repeat(6 * dof + 1).as_bytes())?;
    }
    f.write_all(b"\n")
}

/// Writes `trace.csv` as the run goes: a [`RunObserver`]. The columns are known at the
/// first step (on a robot, at the first step with a joint sample: the rows before it
/// wait in memory); [`TraceRecorder::finish`] writes what is left and reports the first
/// error met.
pub struct TraceRecorder {
    path: PathBuf,
    writer: Option<BufWriter<OutputFile>>,
    /// Whether the run has joints (`None`: not known before `on_start`).
    robot: Option<bool>,
    /// The columns, once known: points and joints.
    columns: Option<(usize, Option<usize>)>,
    waiting: Vec<StepRecord>,
    rows: u64,
    flushes: FlushSchedule,
    error: Option<String>,
}

impl std::fmt::Debug for TraceRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TraceRecorder")
            .field("path", &self.path)
            .field("rows", &self.rows)
            .field("error", &self.error)
            .finish()
    }
}

impl TraceRecorder {
    /// Create the file (its folder must exist).
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let file = OutputFile::create(path).map_err(|e| RecordError {
            path: path.to_owned(),
            reason: format!("cannot create: {e}"),
        })?;
        Ok(Self {
            path: path.to_owned(),
            writer: Some(BufWriter::with_capacity(1 << 20, file)),
            robot: None,
            columns: None,
            waiting: Vec::new(),
            rows: 0,
            flushes: FlushSchedule::default(),
            error: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rows written so far (complete in the file after the next flush).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    fn fail(&mut self, e: std::io::Error) {
        self.error
            .get_or_insert_with(|| format!("cannot write: {e}"));
        self.writer = None;
    }

    fn start(&mut self, columns: (usize, Option<usize>)) {
        self.columns = Some(columns);
        if let Some(w) = self.writer.as_mut() {
            if let Err(e) = writeln!(w, "{}", header(columns.0, columns.1)) {
                self.fail(e);
            }
        }
        for r in std::mem::take(&mut self.waiting) {
            self.put(&r);
        }
    }

    fn put(&mut self, r: &StepRecord) {
        let Some((points, dof)) = self.columns else {
            return;
        };
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        match write_row(w, r, points, dof) {
            Ok(()) => self.rows += 1,
            Err(e) => self.fail(e),
        }
    }

    /// Take a step's record.
    pub fn record(&mut self, r: &StepRecord) {
        if self.columns.is_none() {
            let points = r.measured_px.len();
            match (self.robot, &r.joints) {
                (_, Some(j)) => self.start((points, Some(j.q.len()))),
                (Some(true), None) => {
                    self.waiting.push(r.clone());
                    return;
                }
                (_, None) => self.start((points, None)),
            }
        }
        self.put(r);
        if self.flushes.due(r.time_s) {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if let Some(Err(e)) = self.writer.as_mut().map(|w| w.flush()) {
            self.fail(e);
        }
    }

    /// Write what is left and close the file; the first error met, if any. Idempotent.
    pub fn finish(&mut self) -> Result<u64, RecordError> {
        if self.columns.is_none() {
            let waiting = std::mem::take(&mut self.waiting);
            let points = waiting.first().map(|r| r.measured_px.len()).unwrap_or(0);
            self.start((points, None));
            for r in &waiting {
                self.put(r);
            }
        }
        self.flush();
        self.writer = None;
        match &self.error {
            Some(reason) => Err(RecordError {
                path: self.path.clone(),
                reason: reason.clone(),
            }),
            None => Ok(self.rows),
        }
    }
}

impl RunObserver for TraceRecorder {
    fn on_start(&mut self, context: &RunContext<'_>) {
        self.robot = Some(context.scenario.robot.is_some());
    }
    fn on_step(&mut self, step: &StepRecord, _extras: &StepExtras<'_>) {
        self.record(step);
    }
    fn wants_extras(&self) -> bool {
        false
    }
    fn on_end(&mut self, _summary: &Summary) {
        self.flush();
    }
}

impl Drop for TraceRecorder {
    fn drop(&mut self) {
        self.flush();
    }
}

/// Write a whole trace at once (the columns of [`TraceRecorder`]).
pub fn write_trace_csv(path: &Path, trace: &[StepRecord]) -> Result<u64, RecordError> {
    let mut t = TraceRecorder::create(path)?;
    t.robot = Some(trace.iter().any(|r| r.joints.is_some()));
    for r in trace {
        t.record(r);
    }
    t.finish()
}
