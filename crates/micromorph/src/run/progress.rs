//! Progress output: a bar with ETA on a terminal, a plain log line every N steps elsewhere.

use std::io::IsTerminal;
use std::time::Instant;

/// A progress display: a bar with ETA on a terminal, a plain line every `every` steps elsewhere.
pub(super) struct Progress {
    label: &'static str,
    total: u64,
    start: Instant,
    tty: bool,
    every: u64,
    last: Instant,
    quiet: bool,
}

impl Progress {
    pub(super) fn new(label: &'static str, total: u64, every: u64, quiet: bool) -> Self {
        Progress {
            label,
            total,
            start: Instant::now(),
            tty: std::io::stderr().is_terminal(),
            every,
            last: Instant::now(),
            quiet,
        }
    }

    pub(super) fn update(&mut self, done: u64, time: f64, extra: &str) {
        if self.quiet {
            return;
        }
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = if done > 0 {
            elapsed * (self.total.saturating_sub(done)) as f64 / done as f64
        } else {
            0.0
        };
        let pct = 100.0 * done as f64 / self.total.max(1) as f64;
        if self.tty {
            if self.last.elapsed().as_secs_f64() < 0.25 && done < self.total {
                return;
            }
            self.last = Instant::now();
            let filled = (pct / 5.0) as usize;
            eprint!(
                "\r{} [{}{}] {pct:5.1}% step {done}/{} t = {time:.4} s ETA {}{extra}   ",
                self.label,
                "#".repeat(filled.min(20)),
                "-".repeat(20 - filled.min(20)),
                self.total,
                duration(eta)
            );
            if done >= self.total {
                eprintln!();
            }
        } else if done.is_multiple_of(self.every) || done == self.total {
            eprintln!(
                "{}: step {done}/{} ({pct:.1}%), t = {time:.5} s, elapsed {}, ETA {}{extra}",
                self.label,
                self.total,
                duration(elapsed),
                duration(eta)
            );
        }
    }

    pub(super) fn finish(&self) {
        if self.tty && !self.quiet {
            eprintln!();
        }
    }
}

fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}
