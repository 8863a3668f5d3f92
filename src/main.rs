//! `servocell`: the command line. Parsing, calling the library, printing errors.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use servocell::offline::prepare;
use servocell::record::{write_plan, write_trace_csv};
use servocell::run::{acquisition_sensor, run, RunOptions, Status};
use servocell::scenario::Scenario;
use servocell::sensing::SensingKind;
use servocell::vision::detection::{detect_image, TargetKind};

#[derive(Parser)]
#[command(
    name = "servocell",
    version,
    about = "IBVS along image paths planned off-line, in a simulated workcell"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum SensingArg {
    Projected,
    Rendered,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario end to end; writes DIR/summary.json and DIR/trace.csv.
    Run {
        scenario: PathBuf,
        /// Output folder (default: out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Servo without planning (x_d = x_f, ẋ_d = 0).
        #[arg(long)]
        no_plan: bool,
        /// Override the scenario's sensing.
        #[arg(long, value_enum)]
        sensing: Option<SensingArg>,
    },
    /// Plan off-line only; writes the planned trajectories and the FOV report.
    Plan {
        scenario: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Check a scenario and say what is wrong, by field.
    Validate { scenario: PathBuf },
    /// Detect the dots (centroids, rim ellipses, marker, labelling order) of a PNG.
    Detect {
        image: PathBuf,
        #[arg(long, value_enum, default_value = "planar")]
        target: TargetArg,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum TargetArg {
    Planar,
    Coaxial,
}

/// Print a line to stdout; a closed pipe (`servocell run … | head`) is not an error.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn load(path: &Path, sensing: Option<SensingArg>) -> Result<Scenario> {
    let s = Scenario::load(path)?;
    let Some(kind) = sensing else { return Ok(s) };
    let mut file = s.file;
    file.sensing.kind = match kind {
        SensingArg::Projected => SensingKind::Projected,
        SensingArg::Rendered => SensingKind::Rendered,
    };
    Ok(Scenario::from_file(file, path)?)
}

fn dispatch(command: Command) -> Result<ExitCode> {
    match command {
        Command::Detect {
            image,
            target,
            json,
        } => {
            let img = image::open(&image)
                .with_context(|| format!("{}: cannot read the image", image.display()))?
                .to_luma8();
            let kind = match target {
                TargetArg::Planar => TargetKind::Planar,
                TargetArg::Coaxial => TargetKind::Coaxial,
            };
            let d = detect_image(&img, kind);
            if json {
                say!("{}", serde_json::to_string_pretty(&d)?);
            } else {
                say!("{}", d.table());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Validate { scenario } => {
            let s = load(&scenario, None)?;
            say!(
                "{}: ok ({} points, platform {}, sensing {}, target in view in all {} views)",
                scenario.display(),
                s.points.len(),
                s.file.platform.name(),
                s.sensing().kind.name(),
                if s.target_from_auxiliary.is_some() {
                    3
                } else {
                    2
                }
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Run {
            scenario,
            out,
            no_plan,
            sensing,
        } => {
            let s = load(&scenario, sensing)?;
            let dir = out.unwrap_or_else(|| Path::new("out").join(&s.name));
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
            let output = run(&s, &RunOptions { no_plan });
            let summary_path = dir.join("summary.json");
            output
                .summary
                .write(&summary_path)
                .with_context(|| format!("{}: cannot write", summary_path.display()))?;
            let trace_path = dir.join("trace.csv");
            write_trace_csv(&trace_path, &output.trace)
                .with_context(|| format!("{}: cannot write", trace_path.display()))?;
            say!("{}", output.summary.one_line());
            let expectations = s.file.expect.as_ref().map(|e| e.check(&output.summary));
            match &expectations {
                Some(Ok(())) => say!("expectations of [expect]: met"),
                Some(Err(failures)) => {
                    for f in failures {
                        say!("expectation not met: {f}");
                    }
                }
                None => {}
            }
            let ok = match expectations {
                Some(result) => result.is_ok(),
                None => output.summary.status == Status::Converged,
            };
            Ok(if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::Plan { scenario, out } => {
            let s = load(&scenario, None)?;
            let mut sensor = acquisition_sensor(&s);
            let task = prepare(&s, &mut sensor, true)
                .with_context(|| format!("{}: off-line stage failed", scenario.display()))?;
            let choice = task.plan.as_ref().expect("planning requested");
            write_plan(
                &out,
                &task,
                choice,
                &s.camera,
                s.planner().variant.to_string(),
            )
            .with_context(|| format!("{}: cannot write the plan", out.display()))?;
            let c = choice.chosen();
            say!(
                "{}: variant {} (min margin {:.1} px, {}) — wrote {}",
                s.name,
                c.variant.name(),
                c.min_margin_px,
                if c.feasible { "feasible" } else { "INFEASIBLE" },
                out.display()
            );
            say!("{}", choice.reason);
            Ok(ExitCode::SUCCESS)
        }
    }
}
