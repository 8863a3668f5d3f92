//! `servocell`: the command line. Parsing, calling the library, printing errors.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use servocell::offline::prepare;
use servocell::record::{record_run, write_plan, OutputOptions};
use servocell::run::{acquisition_sensor, RunOptions, Status};
use servocell::scenario::Scenario;
use servocell::sensing::SensingKind;

#[derive(Parser)]
#[command(
    name = "servocell",
    version,
    about = "IBVS along image paths planned off-line, in a simulated workcell"
)]
struct Cli {
    /// More log output on stderr (-v info, -vv debug, -vvv trace; RUST_LOG overrides).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// No progress bar.
    #[arg(short, long, global = true)]
    quiet: bool,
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
    /// Run a scenario end to end; writes DIR/summary.json, DIR/trace.csv, DIR/run.mcap
    /// and DIR/plots/.
    Run {
        scenario: PathBuf,
        /// Output folder (default: out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the MCAP recording here instead of DIR/run.mcap.
        #[arg(long, conflicts_with = "no_mcap")]
        mcap: Option<PathBuf>,
        /// Write no MCAP recording.
        #[arg(long)]
        no_mcap: bool,
        /// Write an animated GIF of the camera view with the features and planned paths.
        #[arg(long)]
        gif: Option<PathBuf>,
        /// GIF frames per simulated second.
        #[arg(long, default_value_t = servocell::record::gif::GIF_FPS)]
        gif_fps: f64,
        /// Write no plots.
        #[arg(long)]
        no_plots: bool,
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
}

/// Print a line to stdout; a closed pipe (`servocell run … | head`) is not an error.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

fn init_logs(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(format!("servocell={level}")));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .without_time()
        .try_init();
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logs(cli.verbose);
    match dispatch(cli.command, cli.quiet) {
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

fn dispatch(command: Command, quiet: bool) -> Result<ExitCode> {
    match command {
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
            mcap,
            no_mcap,
            gif,
            gif_fps,
            no_plots,
            no_plan,
            sensing,
        } => {
            let s = load(&scenario, sensing)?;
            let dir = out.unwrap_or_else(|| Path::new("out").join(&s.name));
            let mut outputs = OutputOptions::in_dir(&dir);
            if no_mcap {
                outputs.mcap = None;
            } else if let Some(m) = mcap {
                outputs.mcap = Some(m);
            }
            outputs.gif = gif;
            outputs.gif_fps = gif_fps;
            outputs.plots = !no_plots;
            outputs.quiet = quiet;
            let (output, files) = record_run(&s, &RunOptions { no_plan }, &outputs)?;
            say!("{}", output.summary.one_line());
            say!(
                "wrote {}{}{}{}",
                dir.display(),
                files
                    .mcap
                    .as_ref()
                    .map(|(p, st)| format!(", {} ({} messages)", p.display(), st.messages))
                    .unwrap_or_default(),
                files
                    .gif
                    .as_ref()
                    .map(|(p, n)| format!(", {} ({n} frames)", p.display()))
                    .unwrap_or_default(),
                if files.plots.is_empty() {
                    String::new()
                } else {
                    format!(", {} plot files", files.plots.len())
                }
            );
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
