//! The command line's display of the engine's and the protocols' progress reports: an indicatif
//! bar or spinner on stderr per task (drawn only where stderr is a terminal) and lines on stderr
//! (above the bar where one is drawn).

use crate::progress::{Progress, Reporter};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::{Arc, Mutex};

/// Bars and lines on stderr.
#[derive(Default)]
pub struct Bars {
    bar: Mutex<Option<ProgressBar>>,
}

impl Bars {
    /// A shared reporter drawing on stderr.
    pub fn reporter() -> Reporter {
        Arc::new(Bars::default())
    }

    fn current(&self) -> Option<ProgressBar> {
        self.bar.lock().ok().and_then(|b| b.clone())
    }
}

impl Progress for Bars {
    fn start(&self, name: &str, len: Option<u64>, unit: &str) {
        let (bar, template) = match len {
            Some(n) => (
                ProgressBar::new(n),
                format!("{{prefix}} {{bar:30}} {{pos}}/{{len}} {unit} {{elapsed}} {{msg}}"),
            ),
            None => (
                ProgressBar::new_spinner(),
                format!("{{prefix}} {{spinner}} {{elapsed_precise}} {{pos}} {unit} ({{per_sec}}) {{msg}}"),
            ),
        };
        bar.set_style(
            ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_prefix(name.to_string());
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(bar);
        }
    }

    fn set(&self, pos: u64, message: &str) {
        if let Some(b) = self.current() {
            b.set_position(pos);
            b.set_message(message.to_string());
        }
    }

    fn inc(&self, n: u64) {
        if let Some(b) = self.current() {
            b.inc(n);
        }
    }

    fn line(&self, text: &str) {
        match self.current() {
            Some(b) if !b.is_hidden() => b.println(text),
            _ => eprintln!("{text}"),
        }
    }

    fn finish(&self) {
        let bar = self.bar.lock().ok().and_then(|mut b| b.take());
        if let Some(b) = bar {
            b.finish_and_clear();
        }
    }
}
