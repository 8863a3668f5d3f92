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
    /// Monte Carlo noise sweep of a coaxial scenario (thesis Fig. 6.18), or `sweep merge DIR`.
    Sweep {
        /// The sweep file, or `merge` followed by the folder of shard files.
        sweep: PathBuf,
        /// With `merge`: the folder holding `trials-K-of-N.csv`.
        dir: Option<PathBuf>,
        /// Output folder (default: out/sweeps/<sweep file stem>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only shard K of N (0 ≤ K < N): trials with index mod N = K.
        #[arg(long)]
        shard: Option<servocell::sweep::Shard>,
        /// Override the number of trials per noise level.
        #[arg(long)]
        trials: Option<usize>,
    },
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
        Command::Sweep {
            sweep,
            dir,
            out,
            shard,
            trials,
        } => {
            use servocell::sweep;
            if sweep.as_os_str() == "merge" {
                let dir =
                    dir.context("`servocell sweep merge DIR`: give the folder of the shard files")?;
                let agg = sweep::merge(&dir, None)?;
                for a in &agg {
                    say!("σ = {:.2} px: {} trials, translation {:.3} ± {:.3} %, rotation {:.3} ± {:.3} %", a.sigma_px, a.trials, a.translation_percent_mean, a.translation_percent_std, a.rotation_percent_mean, a.rotation_percent_std);
                }
                say!("wrote {}", dir.join("trials.csv").display());
                return Ok(ExitCode::SUCCESS);
            }
            let mut sw = sweep::Sweep::load(&sweep)?;
            if let Some(n) = trials {
                anyhow::ensure!(n > 0, "--trials must be at least 1");
                sw.file.trials = n;
            }
            let stem = sweep
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sweep".into());
            let dir = out.unwrap_or_else(|| Path::new("out").join("sweeps").join(stem));
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
            let total = match shard {
                Some(s) => (0..sw.len()).filter(|i| i % s.count == s.index).count(),
                None => sw.len(),
            };
            let bar = indicatif::ProgressBar::new(total as u64);
            let rows = sw.run(shard, &|| bar.inc(1));
            bar.finish_and_clear();
            match shard {
                Some(s) => {
                    let path = dir.join(format!("trials-{}-of-{}.csv", s.index, s.count));
                    sweep::write_trials(&path, &rows)
                        .with_context(|| format!("{}: cannot write", path.display()))?;
                    say!("shard {}/{}: {} trials — wrote {} (combine with `servocell sweep merge {}`)", s.index, s.count, rows.len(), path.display(), dir.display());
                }
                None => {
                    let path = dir.join("trials.csv");
                    sweep::write_trials(&path, &rows)
                        .with_context(|| format!("{}: cannot write", path.display()))?;
                    let agg = sweep::aggregate(&rows);
                    sweep::write_aggregate(&dir, &agg, None).with_context(|| {
                        format!("{}: cannot write the aggregate", dir.display())
                    })?;
                    for a in &agg {
                        say!("σ = {:.2} px: {} trials ({} failed), translation {:.3} ± {:.3} %, rotation {:.3} ± {:.3} %", a.sigma_px, a.trials, a.failed, a.translation_percent_mean, a.translation_percent_std, a.rotation_percent_mean, a.rotation_percent_std);
                    }
                    say!("wrote {}", dir.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Plan { scenario, out } => {
            let s = load(&scenario, None)?;
            anyhow::ensure!(
                s.coaxial.is_none(),
                "{}: `servocell plan` handles planar targets only in this build; `servocell run` plans and runs coaxial targets (the plan is in summary.json)",
                scenario.display()
            );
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
