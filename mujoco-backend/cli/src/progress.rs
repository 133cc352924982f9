//! The progress bar of the long subcommands, and printing above it.

use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps labelled `what`.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {prefix} [{elapsed_precise}] [{bar:30}] {pos}/{len} {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(what.to_owned());
    bar
}

/// Prints above the bar (and also when the bar is hidden, e.g. output is piped).
pub fn say(bar: &ProgressBar, text: impl AsRef<str>) {
    bar.suspend(|| println!("{}", text.as_ref()));
}

/// What is running now on the worker threads, shown as the bar's message.
pub struct Running {
    bar: ProgressBar,
    labels: Mutex<Vec<String>>,
}

/// A job shown as running until this is dropped.
pub struct RunningJob<'a> {
    running: &'a Running,
    label: String,
}

impl Running {
    pub fn new(bar: &ProgressBar) -> Self {
        Self {
            bar: bar.clone(),
            labels: Mutex::new(Vec::new()),
        }
    }

    /// Shows `label` among the running jobs until the returned guard drops.
    pub fn start(&self, label: String) -> RunningJob<'_> {
        self.update(|labels| labels.push(label.clone()));
        RunningJob {
            running: self,
            label,
        }
    }

    fn update(&self, change: impl FnOnce(&mut Vec<String>)) {
        let mut labels = self
            .labels
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        change(&mut labels);
        self.bar.set_message(labels.join(" | "));
    }
}

impl Drop for RunningJob<'_> {
    fn drop(&mut self) {
        self.running.update(|labels| {
            if let Some(k) = labels.iter().position(|l| *l == self.label) {
                labels.remove(k);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_lists_the_running_jobs_in_start_order() {
        let bar = ProgressBar::hidden();
        let running = Running::new(&bar);
        let e1 = running.start("E1".into());
        let e3 = running.start("E3 seed 11".into());
        assert_eq!(bar.message(), "E1 | E3 seed 11");
        drop(e1);
        assert_eq!(bar.message(), "E3 seed 11");
        let again = running.start("E3 seed 11".into());
        drop(e3);
        assert_eq!(bar.message(), "E3 seed 11", "one of two equal labels stays");
        drop(again);
        assert_eq!(bar.message(), "");
    }
}
