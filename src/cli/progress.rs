//! Progress bars for long reads: drawn on a terminal, silent otherwise.

use std::io::IsTerminal;
use std::path::Path;

use fenestra::cloud::Batch;
use fenestra::io::{FileError, PointReader};
use indicatif::{ProgressBar, ProgressStyle};

use super::Global;

fn bar(global: &Global, label: &str, total: Option<u64>) -> ProgressBar {
    if global.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total.unwrap_or(0));
    let style = ProgressStyle::with_template(
        "{msg} [{bar:40}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} eta {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(label.to_string());
    bar
}

/// Streams every batch of `reader` into `each`, drawing a bar for `path`.
pub fn read_with_progress(
    global: &Global,
    path: &Path,
    reader: &mut dyn PointReader,
    mut each: impl FnMut(Batch),
) -> Result<(), FileError> {
    let bar = bar(global, &path.display().to_string(), reader.progress().total);
    let result = (|| {
        while let Some(batch) = reader.next_batch()? {
            each(batch);
            bar.set_position(reader.progress().done);
        }
        Ok(())
    })();
    bar.finish_and_clear();
    result
}
