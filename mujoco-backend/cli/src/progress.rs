//! The progress bar of the long subcommands, and printing above it.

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
