//! Progress on stderr for runs longer than a second: a bar on a terminal; otherwise (a
//! log file, CI, a pipe) one line at each further 10 % with the elapsed time and the
//! time left, `gyrocomp: imoa 40 % (3.1 s, 4.6 s left)`.

use gyrocomp_report::experiment::runs::ProgressSink;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A progress bar that stays hidden for its first second.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    /// Lines instead of a bar (stderr is not a terminal).
    lines: bool,
    /// The last tenth printed as a line.
    tenth: u64,
    msg: String,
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
            lines: !std::io::stderr().is_terminal(),
            tenth: 0,
            msg: msg.to_string(),
        }
    }

    /// Set the position; the bar (or the first line) appears once a second has passed.
    pub fn set(&mut self, pos: u64) {
        let late = self.start.elapsed() > Duration::from_secs(1);
        if self.lines {
            self.bar.set_position(pos);
            let len = self.bar.length().unwrap_or(1).max(1);
            let tenth = (pos.min(len) * 10 / len).min(10);
            if late && tenth > self.tenth && tenth < 10 {
                self.tenth = tenth;
                let el = self.start.elapsed().as_secs_f64();
                let left = el * (len - pos.min(len)) as f64 / pos.max(1) as f64;
                eprintln!(
                    "gyrocomp: {} {} % ({el:.1} s, {left:.1} s left)",
                    self.msg,
                    tenth * 10
                );
            }
            return;
        }
        if !self.shown && late {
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

    /// Change the message (a new stage: its lines start again from 0 %).
    pub fn message(&mut self, msg: &str) {
        if self.lines && msg != self.msg {
            self.tenth = 0;
        }
        self.msg = msg.to_string();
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
        if let Ok(mut b) = self.0.lock() {
            b.message(msg);
        }
    }
}
