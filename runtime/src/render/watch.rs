//! `wrinkle watch`: re-render a preview every time its source is saved.
//!
//! The folder holding the source is watched (not the file: editors that
//! save by writing a new file and renaming it would orphan a watch on the
//! old one). Events for the source's name start a quiet period; once no
//! event has arrived for `debounce`, the file is read and, if its bytes
//! changed, compiled and rendered. A failure is reported and the last good
//! image stays in place (outputs are only ever replaced atomically).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use notify::{RecursiveMode, Watcher};

use super::env::Environment;
use super::preview::{self, PreviewError, PreviewOptions, Timings};
use super::raycast::{Progress, RenderError};

/// What to watch, and where the image goes.
#[derive(Clone, Debug)]
pub struct WatchConfig {
    pub input: PathBuf,
    pub output: PathBuf,
    pub options: PreviewOptions,
    /// The quiet period after the last event before rendering (~100 ms).
    pub debounce: Duration,
}

/// What happened on a change.
#[derive(Clone, Debug)]
pub enum WatchEvent {
    /// A new image was written.
    Rendered { output: PathBuf, timings: Timings },
    /// Compiling or rendering failed (the message holds the diagnostics);
    /// the previous image is untouched.
    Failed(String),
    /// The watcher is set up and waiting for changes.
    Waiting,
}

/// Renders once, then again after every debounced change, until `stop`
/// is raised. Errors only when the folder cannot be watched.
pub fn watch(
    config: &WatchConfig,
    env: &Environment,
    progress: &dyn Progress,
    stop: &AtomicBool,
    report: &mut dyn FnMut(WatchEvent),
) -> Result<(), PreviewError> {
    preview::check_options(&config.options)?;
    let name = config
        .input
        .file_name()
        .ok_or_else(|| {
            PreviewError::Io(format!(
                "cannot watch {}: not a file name",
                config.input.display()
            ))
        })?
        .to_owned();
    let folder = crate::output::folder_of(&config.input).to_path_buf();
    let (tx, rx) = mpsc::channel();
    let mut watcher = notify::recommended_watcher(tx)
        .map_err(|e| PreviewError::Io(format!("cannot watch {}: {e}", folder.display())))?;
    watcher
        .watch(&folder, RecursiveMode::NonRecursive)
        .map_err(|e| PreviewError::Io(format!("cannot watch {}: {e}", folder.display())))?;

    let mut last_bytes: Option<Vec<u8>> = None;
    render_if_changed(config, env, progress, stop, &mut last_bytes, report);
    report(WatchEvent::Waiting);
    let mut pending_since: Option<Instant> = None;
    let poll = Duration::from_millis(20);
    while !stop.load(Ordering::Relaxed) {
        match rx.recv_timeout(poll) {
            Ok(Ok(event)) => {
                if event
                    .paths
                    .iter()
                    .any(|p| p.file_name() == Some(name.as_os_str()))
                {
                    pending_since = Some(Instant::now());
                }
            }
            // A watcher error (queue overflow): re-read to be safe.
            Ok(Err(_)) => pending_since = Some(Instant::now()),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if let Some(since) = pending_since
            && since.elapsed() >= config.debounce
        {
            pending_since = None;
            if render_if_changed(config, env, progress, stop, &mut last_bytes, report) {
                report(WatchEvent::Waiting);
            }
        }
    }
    Ok(())
}

/// Reads the source and renders it unless the bytes are what was last
/// tried. Returns whether it tried.
fn render_if_changed(
    config: &WatchConfig,
    env: &Environment,
    progress: &dyn Progress,
    stop: &AtomicBool,
    last_bytes: &mut Option<Vec<u8>>,
    report: &mut dyn FnMut(WatchEvent),
) -> bool {
    let bytes = match std::fs::read(&config.input) {
        Ok(b) => b,
        Err(e) => {
            // Mid-save the file may be briefly missing; the next event retries.
            *last_bytes = None;
            report(WatchEvent::Failed(format!(
                "error: cannot read {}: {e}",
                config.input.display()
            )));
            return true;
        }
    };
    if last_bytes.as_deref() == Some(&bytes[..]) {
        return false;
    }
    let result = render_to_file(
        &bytes,
        &config.input,
        &config.output,
        &config.options,
        env,
        progress,
        stop,
    );
    *last_bytes = Some(bytes);
    match result {
        Ok(timings) => report(WatchEvent::Rendered {
            output: config.output.clone(),
            timings,
        }),
        Err(PreviewError::Render(RenderError::Cancelled)) => {}
        Err(e) => report(WatchEvent::Failed(e.to_string())),
    }
    true
}

fn render_to_file(
    bytes: &[u8],
    input: &Path,
    output: &Path,
    options: &PreviewOptions,
    env: &Environment,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<Timings, PreviewError> {
    let name = input.display().to_string();
    let preview = preview::preview_source(bytes, &name, options, env, progress, Some(stop))?;
    let png = preview::encode_png(&preview.image)?;
    preview::write_atomically(output, &png)?;
    Ok(preview.timings)
}
