//! Progress bars for long runs: on a terminal only, and never with `--quiet`.

use std::io::IsTerminal as _;

use indicatif::{ProgressBar, ProgressStyle};
use voltrack::core::Reporter;

/// Reports pipeline progress as a bar on stderr.
pub struct BarReporter {
    bar: Option<ProgressBar>,
}

impl BarReporter {
    /// A bar if stderr is a terminal and `quiet` is off; otherwise silent.
    pub fn new(quiet: bool, label: &str) -> Self {
        let show = !quiet && std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
        let bar = show.then(|| {
            let bar = ProgressBar::new(0);
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg} [{bar:30}] {pos}/{len} frames ({per_sec}, eta {eta})",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar.set_message(label.to_owned());
            bar
        });
        Self { bar }
    }
}

impl Reporter for BarReporter {
    fn on_frame(&self, frame: usize, frame_count_hint: Option<usize>) {
        if let Some(bar) = &self.bar {
            if let Some(n) = frame_count_hint {
                bar.set_length(n as u64);
            }
            bar.set_position(frame as u64 + 1);
        }
    }

    fn on_finish(&self, _frames: usize) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
