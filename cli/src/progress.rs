//! The progress line long work prints on stderr (issue 7).

use mokey_core::pipeline;

/// A progress line on stderr for work that runs long: a bar redrawn in
/// place on a terminal; elsewhere a line every ten seconds, or nothing
/// when the output is JSON for a program.
pub struct ProgressLine {
    start: std::time::Instant,
    last: Option<std::time::Instant>,
    terminal: bool,
    quiet: bool,
    drawn: bool,
}

impl ProgressLine {
    pub fn new(json: bool) -> Self {
        use std::io::IsTerminal as _;
        let terminal = std::io::stderr().is_terminal();
        Self {
            start: std::time::Instant::now(),
            last: None,
            terminal,
            quiet: json && !terminal,
            drawn: false,
        }
    }

    /// Whether a line is due now (and marks it shown).
    fn due(&mut self) -> bool {
        let elapsed = self.start.elapsed().as_secs_f64();
        let every = if self.terminal { 0.2 } else { 10.0 };
        if self.quiet
            || elapsed < if self.terminal { 1.0 } else { 10.0 }
            || self.last.is_some_and(|l| l.elapsed().as_secs_f64() < every)
        {
            return false;
        }
        self.last = Some(std::time::Instant::now());
        true
    }

    /// `done` of `total` steps of `what`.
    pub fn steps(&mut self, what: &str, done: usize, total: usize) {
        if self.due() {
            let elapsed = self.start.elapsed().as_secs_f64();
            self.show(&format!(
                "mokey: {what} {done} of {total} ({})",
                mokey_core::cost::human_seconds(elapsed)
            ));
        }
    }

    fn show(&mut self, text: &str) {
        if self.terminal {
            eprint!("\r\x1b[K{text}");
            self.drawn = true;
        } else {
            eprintln!("{text}");
        }
    }

    pub fn report(&mut self, progress: pipeline::Progress) {
        if !self.due() {
            return;
        }
        let elapsed = self.start.elapsed().as_secs_f64();
        let text = match progress {
            pipeline::Progress::Table(done) => {
                let left = if done > 0.0 {
                    format!(
                        ", about {} left",
                        mokey_core::cost::human_seconds(elapsed * (1.0 - done) / done)
                    )
                } else {
                    String::new()
                };
                format!(
                    "mokey: segment-cost table {:.0}% ({}{left})",
                    100.0 * done,
                    mokey_core::cost::human_seconds(elapsed)
                )
            }
            pipeline::Progress::Search(runs) => format!(
                "mokey: searching for the count, {runs} runs ({})",
                mokey_core::cost::human_seconds(elapsed)
            ),
        };
        self.show(&text);
    }
}

impl Drop for ProgressLine {
    fn drop(&mut self) {
        if self.drawn {
            eprint!("\r\x1b[K");
        }
    }
}
