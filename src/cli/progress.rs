//! Progress bars on stderr that appear only for runs longer than a second.

use crate::experiment::runs::ProgressSink;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A progress bar that stays hidden for its first second.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
}

impl Progress {
    /// A bar of `len` steps with a message.
    pub fn new(len: u64, msg: &str) -> Self {
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{msg:>14} [{bar:36}] {pos}/{len} ({elapsed}, eta {eta})")
                .expect("static template")
                .progress_chars("=> "),
        );
        bar.set_message(msg.to_string());
        Self {
            bar,
            start: Instant::now(),
            shown: false,
        }
    }

    /// Set the position; the bar appears once a second has passed.
    pub fn set(&mut self, pos: u64) {
        if !self.shown && self.start.elapsed() > Duration::from_secs(1) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar.set_position(pos);
    }

    /// Set the length.
    pub fn set_len(&mut self, len: u64) {
        self.bar.set_length(len.max(1));
    }

    /// Advance by one.
    pub fn inc(&mut self) {
        let p = self.bar.position() + 1;
        self.set(p);
    }

    /// Change the message.
    pub fn message(&self, msg: &str) {
        self.bar.set_message(msg.to_string());
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A progress bar that experiments report to from their worker threads.
pub struct Bar(Mutex<Progress>);

impl Bar {
    /// A hidden bar with a message; its length comes with the first update.
    pub fn new(msg: &str) -> Self {
        Bar(Mutex::new(Progress::new(1, msg)))
    }

    /// Remove the bar.
    pub fn finish(&self) {
        if let Ok(b) = self.0.lock() {
            b.finish();
        }
    }
}

impl ProgressSink for Bar {
    fn update(&self, done: u64, total: u64) {
        if let Ok(mut b) = self.0.lock() {
            b.set_len(total);
            b.set(done);
        }
    }
    fn message(&self, msg: &str) {
        if let Ok(b) = self.0.lock() {
            b.message(msg);
        }
    }
}
