//! Where a whole `render` process spends its time, for `--stats`: phases
//! measured back to back on the host clock from the start of `main`, so that
//! they add up to the process's wall time, less what follows the report
//! (writing a `--stats FILE`, outputs that are not regular files, the
//! renames) and the loader's work before `main`.

use std::sync::OnceLock;
use std::time::Instant;

use serde_json::{json, Map, Value};

static STARTED: OnceLock<Instant> = OnceLock::new();

/// Starts the process clock; `main` calls it first.
pub fn start() {
    STARTED.get_or_init(Instant::now);
}

/// Consecutive phases of the process: each [`Timeline::mark`] ends one.
pub(crate) struct Timeline {
    last: Instant,
    phases: Vec<(&'static str, f64)>,
}

fn ms(from: Instant, to: Instant) -> f64 {
    to.duration_since(from).as_secs_f64() * 1e3
}

impl Timeline {
    /// The phases so far begin at the process clock's start: the first
    /// mark is named `startup` by the caller (argument parsing).
    pub(crate) fn new() -> Timeline {
        Timeline {
            last: *STARTED.get_or_init(Instant::now),
            phases: Vec::new(),
        }
    }

    /// Ends the current phase as `name`; returns its milliseconds.
    pub fn mark(&mut self, name: &'static str) -> f64 {
        let now = Instant::now();
        let took = ms(self.last, now);
        self.last = now;
        self.phases.push((name, took));
        took
    }

    /// Splits the last phase: `part` of its milliseconds become `name`,
    /// placed before it (a phase that measured a part of itself).
    pub fn split_last(&mut self, name: &'static str, part: f64) {
        if let Some((_, last)) = self.phases.last_mut() {
            let part = part.min(*last);
            *last -= part;
            let at = self.phases.len() - 1;
            self.phases.insert(at, (name, part));
        }
    }

    /// `{"wall_ms": …, "<phase>_ms": …}`, the wall clock up to now.
    pub fn to_json(&self) -> Value {
        let mut out = Map::new();
        let wall = ms(*STARTED.get_or_init(Instant::now), Instant::now());
        out.insert("wall_ms".into(), json!(wall));
        for (name, took) in &self.phases {
            out.insert(format!("{name}_ms"), json!(took));
        }
        Value::Object(out)
    }
}
