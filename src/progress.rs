//! Progress bars (indicatif) for runs and sweeps. They draw on stderr only when it is a
//! terminal, and never with `--quiet`; otherwise they are hidden and cost next to
//! nothing.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::observe::{RunContext, RunObserver, StepExtras};
use crate::outcome::{StepRecord, Summary};

fn target(quiet: bool) -> ProgressDrawTarget {
    if quiet {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    }
}

/// A progress bar over the simulated time of one run (up to `stop.max_time_s`).
#[derive(Debug)]
pub struct RunProgress {
    bar: ProgressBar,
}

/// Bar resolution: positions are simulated milliseconds.
const MS: f64 = 1000.0;

impl RunProgress {
    pub fn new(quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), target(quiet));
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos:>6}/{len} ms sim, {elapsed} wall")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        Self { bar }
    }
}

impl RunObserver for RunProgress {
    fn on_start(&mut self, ctx: &RunContext<'_>) {
        self.bar
            .set_length((ctx.scenario.stop().max_time_s * MS).round() as u64);
        self.bar.set_message(ctx.scenario.name.clone());
    }
    fn wants_extras(&self) -> bool {
        false
    }

    fn on_step(&mut self, step: &StepRecord, _extras: &StepExtras<'_>) {
        self.bar.set_position((step.time_s * MS).round() as u64);
    }
    fn on_end(&mut self, _summary: &Summary) {
        self.bar.finish_and_clear();
    }
}

/// A progress bar over the `runs` runs of a sweep (call `inc(1)` after each run and
/// `finish_and_clear()` at the end).
pub fn sweep_progress(runs: u64, quiet: bool) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(runs), target(quiet));
    bar.set_style(
        ProgressStyle::with_template(
            "sweep [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quiet_bars_are_hidden() {
        assert!(RunProgress::new(true).bar.is_hidden());
        assert!(sweep_progress(10, true).is_hidden());
    }
}
