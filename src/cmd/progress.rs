//! Progress of long jobs on standard error: an indicatif bar (done / total, elapsed, ETA),
//! drawn only when standard error is a terminal and `--quiet` was not given, so piped or
//! captured output never holds it. A bar only watches: the jobs report to it through a
//! callback and nothing flows back, so no result depends on it.

use crate::sim::monitor::Event;
use crate::sim::runner::{Frame, Sink, SinkError};
use crate::sim::stepping::AccuracyReport;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Whether bars are drawn, decided once per process from `--quiet` and standard error.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    shown: bool,
}

/// Redraws per second at most: a bar costs nothing a run would notice.
const REDRAW_HZ: u8 = 10;

/// indicatif lets a burst of redraws through its rate limit; the run's bar, updated at
/// every logged frame, is gated to this interval itself.
const SIM_TIME_EVERY: Duration = Duration::from_millis(1000 / REDRAW_HZ as u64);

impl Progress {
    /// Bars drawn unless `quiet` or standard error is not a terminal.
    pub fn new(quiet: bool) -> Self {
        Progress {
            shown: !quiet && std::io::stderr().is_terminal(),
        }
    }

    /// Whether bars are drawn.
    pub fn shown(&self) -> bool {
        self.shown
    }

    fn make(&self, total: u64, style: ProgressStyle, label: &str) -> Bar {
        let pb = if self.shown {
            ProgressBar::with_draw_target(
                Some(total),
                ProgressDrawTarget::stderr_with_hz(REDRAW_HZ),
            )
        } else {
            ProgressBar::hidden()
        };
        pb.set_style(style.progress_chars("=> "));
        pb.set_prefix(label.to_string());
        Bar {
            pb,
            order: Mutex::new(None),
        }
    }

    /// A bar over `total` items (points, variants, runs) named `label`.
    pub fn items(&self, label: &str, total: usize, unit: &str) -> Bar {
        self.make(total as u64, style(&items_template(unit)), label)
    }

    /// A bar over simulated time, 0 to `duration_s`, named `label`.
    pub fn sim_time(&self, label: &str, duration_s: f64) -> Bar {
        fn seconds(v: u64, w: &mut dyn std::fmt::Write) {
            let _ = write!(w, "{:.3}", v as f64 / 1e3);
        }
        let style = style(TIME_TEMPLATE)
            .with_key("sim_s", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                seconds(s.pos(), w)
            })
            .with_key("len_s", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                seconds(s.len().unwrap_or(0), w)
            });
        self.make(ms(duration_s), style, label)
    }
}

fn items_template(unit: &str) -> String {
    format!("{{prefix}} [{{wide_bar}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ETA {{eta}}")
}

/// The templates are constants of this file, checked by its tests.
fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}

const TIME_TEMPLATE: &str =
    "{prefix} [{wide_bar}] {sim_s}/{len_s} s simulated, {elapsed} elapsed, ETA {eta}";

/// Simulated time in whole milliseconds, the bar's position unit.
fn ms(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e3).round() as u64
}

/// One job's bar; cleared from the terminal when dropped.
pub struct Bar {
    pb: ProgressBar,
    // Reports arrive from several threads: the position only moves forward. The run's bar
    // keeps its last redraw here.
    order: Mutex<Option<Instant>>,
}

impl Bar {
    /// `done` of `total` items finished.
    pub fn done(&self, done: usize, total: usize) {
        let _g = self.order.lock().unwrap_or_else(|e| e.into_inner());
        if self.pb.length() != Some(total as u64) {
            self.pb.set_length(total as u64);
        }
        if done as u64 > self.pb.position() {
            self.pb.set_position(done as u64);
        }
    }

    /// The run has simulated up to `t_s` of `duration_s`.
    pub fn sim_time(&self, t_s: f64) {
        let mut last = self.order.lock().unwrap_or_else(|e| e.into_inner());
        if last.is_some_and(|t| t.elapsed() < SIM_TIME_EVERY) {
            return;
        }
        *last = Some(Instant::now());
        let pos = ms(t_s);
        if pos > self.pb.position() {
            self.pb.set_position(pos);
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.pb.finish_and_clear();
    }
}

/// A sink that passes everything on to `inner` unchanged and reports each logged frame's
/// time to `on_frame_t_s`: progress of a run without touching the run loop.
pub struct Watched<'a> {
    inner: &'a mut dyn Sink,
    on_frame_t_s: &'a dyn Fn(f64),
}

impl<'a> Watched<'a> {
    /// `inner`, watched by `on_frame_t_s`.
    pub fn new(inner: &'a mut dyn Sink, on_frame_t_s: &'a dyn Fn(f64)) -> Self {
        Watched {
            inner,
            on_frame_t_s,
        }
    }
}

impl Sink for Watched<'_> {
    fn wants_link_poses(&self) -> bool {
        self.inner.wants_link_poses()
    }
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.inner.frame(frame)?;
        (self.on_frame_t_s)(frame.t_s);
        Ok(())
    }
    fn observes(&self) -> bool {
        self.inner.observes()
    }
    fn observe(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.inner.observe(frame)
    }
    fn event(&mut self, event: &Event) -> Result<(), SinkError> {
        self.inner.event(event)
    }
    fn accuracy(&mut self, report: &AccuracyReport) -> Result<(), SinkError> {
        self.inner.accuracy(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn templates_parse() {
        assert!(ProgressStyle::with_template(&items_template("points")).is_ok());
        assert!(ProgressStyle::with_template(TIME_TEMPLATE).is_ok());
    }

    #[test]
    fn position_only_moves_forward() {
        let bar = Progress { shown: false }.items("t", 4, "points");
        bar.done(3, 4);
        bar.done(2, 4);
        assert_eq!(bar.pb.position(), 3);
        let run = Progress { shown: false }.sim_time("t", 2.0);
        run.sim_time(1.5);
        assert_eq!(run.pb.position(), 1500);
        // Within the redraw interval nothing moves.
        run.sim_time(1.9);
        assert_eq!(run.pb.position(), 1500);
    }
}
