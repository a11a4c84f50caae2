//! Progress bars on stderr (hidden when stderr is not a terminal, as in CI logs), for the
//! commands that render, train and evaluate.

use indicatif::{ProgressBar, ProgressStyle};
use twinpick_perception::classifier::eval::{EvalProgress, TrialScore};
use twinpick_perception::classifier::train::{EpochMetrics, Progress, Stage};

pub fn bar(total: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    let template =
        format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{msg}} (eta {{eta}})");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// Progress bars, one per stage, and a line per epoch.
#[derive(Debug, Default)]
pub struct Bars {
    bar: Option<ProgressBar>,
    epochs: usize,
    prefix: String,
}

impl Progress for Bars {
    fn stage_started(&mut self, stage: Stage, epochs: usize, batches: usize, first_epoch: usize) {
        let bar = bar((epochs * batches) as u64, "batches");
        bar.set_position(((first_epoch - 1) * batches) as u64);
        bar.set_message(format!("{}{}", self.prefix, stage.name()));
        self.bar = Some(bar);
        self.epochs = epochs;
    }

    fn batch_done(&mut self, stage: Stage, epoch: usize, _batch: usize, loss: f64, accuracy: f64) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
            bar.set_message(format!(
                "{}{} epoch {epoch}/{} loss {loss:.3} acc {:.1} %",
                self.prefix,
                stage.name(),
                self.epochs,
                accuracy * 100.0
            ));
        }
    }

    fn epoch_done(&mut self, m: &EpochMetrics) {
        let test = match (m.test_loss, m.test_accuracy) {
            (Some(l), Some(a)) => format!(", held out: loss {l:.3} acc {:.1} %", a * 100.0),
            _ => String::new(),
        };
        let line = format!(
            "{}{} epoch {}/{}: lr {} loss {:.3} acc {:.1} %{test} ({:.1} s)",
            self.prefix,
            m.stage.name(),
            m.epoch,
            self.epochs,
            m.learning_rate,
            m.train_loss,
            m.train_accuracy * 100.0,
            m.seconds
        );
        // Printed even when the bar is hidden (stderr not a terminal, as in CI logs).
        match &self.bar {
            Some(bar) => bar.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
        if m.epoch == self.epochs
            && let Some(bar) = self.bar.take()
        {
            bar.finish_and_clear();
        }
    }
}

impl EvalProgress for Bars {
    fn trial_started(&mut self, trial: usize, trials: usize) {
        self.prefix = format!("trial {trial}/{trials} ");
    }

    fn trial_done(&mut self, s: &TrialScore) {
        eprintln!(
            "trial {}: rgb {:.1} %, depth {:.1} %, fused {:.1} % on {} held-out crops ({:.0} s)",
            s.trial,
            s.rgb * 100.0,
            s.depth * 100.0,
            s.fused * 100.0,
            s.test_samples,
            s.seconds
        );
    }
}
