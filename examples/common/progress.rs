//! Progress on stderr for long example runs (`indicatif`), silenced with `--quiet`.
//!
//! One bar per process, counting simulation steps; the scene runners call [`tick`] as they go,
//! so a figure that chains many runs shows one bar for all of them: elapsed time, the share of
//! steps done, the estimated time left, and the run it is on ([`run`]: "Fig. 6: kBT 1, rate
//! 0.2, phi 0.2 (run 25 of 30)").

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Steps counted by [`tick`], and the count at which [`stop_after`] stops the process.
static TICKED: AtomicU64 = AtomicU64::new(0);
static STOP_AT: AtomicU64 = AtomicU64::new(u64::MAX);

/// The exit status of a run stopped by [`stop_after`].
pub const STOPPED: i32 = 3;

/// Stop the process, with status [`STOPPED`] and no clean-up, once [`tick`] has counted
/// `steps` steps: a kill at a known place, for the tests of restarts (a hidden flag).
pub fn stop_after(steps: Option<u64>) {
    STOP_AT.store(steps.unwrap_or(u64::MAX), Ordering::SeqCst);
}

/// The bar (none before [`start`] and after [`finish`]).
static BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// Runs started and runs expected (0: not counted).
static RUNS: Mutex<(u64, u64)> = Mutex::new((0, 0));

/// The bar, or a hidden one (which draws nothing).
fn bar() -> ProgressBar {
    let bar = BAR.lock().ok().and_then(|g| g.clone());
    bar.unwrap_or_else(ProgressBar::hidden)
}

/// Count the runs: [`run`] then shows "(run k of `total`)".
pub fn expect_runs(total: u64) {
    if let Ok(mut r) = RUNS.lock() {
        *r = (0, total);
    }
}

/// A new run starts: its name, and where it stands among the expected runs, after the bar.
pub fn run(what: &str) {
    let text = match RUNS.lock() {
        Ok(mut r) => {
            r.0 += 1;
            match r.1 {
                0 => what.to_string(),
                n => format!("{what} (run {} of {})", r.0, n.max(r.0)),
            }
        }
        Err(_) => what.to_string(),
    };
    message(&text);
}

/// Start a bar of `total_steps` steps (nothing drawn when `quiet` or stderr is no terminal);
/// under MPI rank 0 draws its share of the runs.
pub fn start(total_steps: u64, quiet: bool) {
    let (rank, size) = dpd_core::study::farm::ranks();
    let total_steps = total_steps.div_ceil(size as u64);
    let bar = match quiet || rank != 0 {
        true => ProgressBar::hidden(),
        false => ProgressBar::with_draw_target(Some(total_steps), ProgressDrawTarget::stderr()),
    };
    if let Ok(style) = ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {percent:>3}% {pos}/{len} steps, eta {eta} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    if let Ok(mut g) = BAR.lock() {
        *g = Some(bar);
    }
}

/// What is running now (shown after the bar).
pub fn message(msg: &str) {
    bar().set_message(msg.to_string());
}

/// Count `steps` more steps.
pub fn tick(steps: u64) {
    bar().inc(steps);
    let done = TICKED.fetch_add(steps, Ordering::SeqCst) + steps;
    if done >= STOP_AT.load(Ordering::SeqCst) {
        eprintln!("stopped after {done} steps, as if killed (--stop-after-steps)");
        std::process::exit(STOPPED);
    }
}

/// Print a line on stdout (rank 0) without tearing the bar.
pub fn println(line: &str) {
    if super::is_root() {
        bar().suspend(|| println!("{line}"));
    }
}

/// Remove the bar.
pub fn finish() {
    if let Some(b) = BAR.lock().ok().and_then(|mut g| g.take()) {
        b.finish_and_clear();
    }
}

/// Runs counted with the elapsed time and the time left, for a line per run instead of a bar.
pub struct RunClock {
    total: u64,
    done: u64,
    started: std::time::Instant,
}

impl RunClock {
    /// Start counting `total` runs.
    pub fn new(total: u64) -> Self {
        let started = std::time::Instant::now();
        Self {
            total,
            done: 0,
            started,
        }
    }

    /// One more run done: "[run 3 of 57, elapsed 0:01:02, eta 0:18:40]".
    pub fn tick(&mut self) -> String {
        self.done += 1;
        let (done, total) = (self.done, self.total.max(self.done));
        let elapsed = self.started.elapsed().as_secs_f64();
        let left = elapsed * (total - done) as f64 / done as f64;
        let (e, l) = (clock(elapsed), clock(left));
        format!("[run {done} of {total}, elapsed {e}, eta {l}]")
    }
}

/// `h:mm:ss`.
pub fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// The library's progress events on this bar: steps ([`tick`]), study runs named ([`run`]).
pub fn events() -> dpd_core::scene::ProgressFn {
    std::sync::Arc::new(|e| match e {
        dpd_core::scene::RunEvent::Steps(n) => tick(n),
        dpd_core::scene::RunEvent::Note(what) => run(what),
        dpd_core::scene::RunEvent::Run { .. } => {}
    })
}

/// An operation counting a simulation's steps (from step `from`) on this bar every `every`.
pub fn counting(every: u64, from: u64) -> dpd_core::io::Progress {
    let seen = AtomicU64::new(from);
    dpd_core::io::Progress::new(every, move |step| {
        tick(step.saturating_sub(seen.swap(step, Ordering::Relaxed)))
    })
}
