//! `watch`: a save re-renders, a broken save keeps the last good image, the
//! stop flag ends the loop.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use wrinkle_runtime::render::env::Environment;
use wrinkle_runtime::render::preview::PreviewOptions;
use wrinkle_runtime::render::raycast::NoProgress;
use wrinkle_runtime::render::watch::{self, WatchConfig, WatchEvent};

fn temp_dir() -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let dir = std::env::temp_dir().join(format!("wrinkle-watch-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Events other than `Waiting`, with a deadline.
fn next_event(rx: &mpsc::Receiver<WatchEvent>) -> WatchEvent {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(WatchEvent::Waiting) => continue,
            Ok(e) => return e,
            Err(e) => panic!("no watch event within a minute: {e}"),
        }
    }
}

/// Waits for the `Waiting` that follows a render, so the next save is seen.
fn wait_idle(rx: &mpsc::Receiver<WatchEvent>) {
    match rx.recv_timeout(Duration::from_secs(60)) {
        Ok(WatchEvent::Waiting) => {}
        other => panic!("expected Waiting, got {other:?}"),
    }
}

fn save(path: &Path, text: &str) {
    // Write-then-rename, as many editors save.
    let tmp = path.with_extension("swp");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

#[test]
fn saves_rerender_and_errors_keep_the_last_good_image() {
    let dir = temp_dir();
    let input = dir.join("live.bump");
    let output = dir.join("live.png");
    save(
        &input,
        "fn height(u: float, v: float) -> float { return 0.02 * sin(u * 40.0); }",
    );
    let config = WatchConfig {
        input: input.clone(),
        output: output.clone(),
        options: PreviewOptions {
            width: 48,
            height: 48,
            spp: 1,
            ..PreviewOptions::default()
        },
        debounce: Duration::from_millis(100),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let worker = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let env = Environment::default();
            watch::watch(&config, &env, &NoProgress, &stop, &mut |e| {
                let _ = tx.send(e);
            })
        })
    };

    // The initial render.
    assert!(matches!(next_event(&rx), WatchEvent::Rendered { .. }));
    wait_idle(&rx);
    let first = std::fs::read(&output).unwrap();

    // First edit: different bumps, different image.
    save(
        &input,
        "fn height(u: float, v: float) -> float { return 0.02 * sin(v * 25.0); }",
    );
    assert!(matches!(next_event(&rx), WatchEvent::Rendered { .. }));
    wait_idle(&rx);
    let second = std::fs::read(&output).unwrap();
    assert_ne!(first, second);

    // Second edit: an albedo changes it again.
    save(
        &input,
        "fn height(u: float, v: float) -> float { return 0.02 * sin(v * 25.0); }
         fn albedo(u: float, v: float) -> vec3 { return vec3(0.9, 0.1, 0.1); }",
    );
    assert!(matches!(next_event(&rx), WatchEvent::Rendered { .. }));
    wait_idle(&rx);
    let third = std::fs::read(&output).unwrap();
    assert_ne!(second, third);

    // A broken save: diagnostics reported, the image stays.
    save(
        &input,
        "fn height(u: float, v: float) -> float { return u +; }",
    );
    match next_event(&rx) {
        WatchEvent::Failed(message) => assert!(message.contains("live.bump"), "{message}"),
        other => panic!("expected a failure, got {other:?}"),
    }
    wait_idle(&rx);
    assert_eq!(std::fs::read(&output).unwrap(), third);

    stop.store(true, Ordering::Relaxed);
    worker.join().unwrap().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
