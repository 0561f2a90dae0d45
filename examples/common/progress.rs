//! Progress on stderr for long example runs (`indicatif`), silenced with `--quiet`.
//!
//! One bar per process, counting simulation steps; the scene runners call [`tick`] as they go,
//! so a figure that chains many runs shows one bar for all of them.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;

static BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// Start a bar of `total_steps` steps (replacing any earlier one); nothing is drawn when
/// `quiet` or when stderr is not a terminal.
pub fn start(total_steps: u64, quiet: bool) {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(total_steps), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {percent:>3}% {pos}/{len} steps, eta {eta} {msg}",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    };
    if let Ok(mut g) = BAR.lock() {
        *g = Some(bar);
    }
}

/// What is running now (shown after the bar).
pub fn message(msg: &str) {
    if let Ok(g) = BAR.lock() {
        if let Some(b) = g.as_ref() {
            b.set_message(msg.to_string());
        }
    }
}

/// Count `steps` more steps.
pub fn tick(steps: u64) {
    if let Ok(g) = BAR.lock() {
        if let Some(b) = g.as_ref() {
            b.inc(steps);
        }
    }
}

/// Print a line on stdout without tearing the bar.
pub fn println(line: &str) {
    match BAR.lock().ok().as_ref().and_then(|g| g.as_ref()) {
        Some(b) => b.suspend(|| println!("{line}")),
        None => println!("{line}"),
    }
}

/// Remove the bar.
pub fn finish() {
    if let Ok(mut g) = BAR.lock() {
        if let Some(b) = g.take() {
            b.finish_and_clear();
        }
    }
}
