//! Ctrl-C during a sweep: what finished is on disk, the log is whole and readable, and the
//! summary says the run was cut; Ctrl-C before anything finished leaves the folder as it
//! was. (Its own test binary: the flag is process-wide.)

mod common;
use common::*;
use std::sync::atomic::Ordering;

#[test]
fn a_cancelled_sweep_leaves_a_readable_log_and_the_finished_trials() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("small.toml");
    std::fs::write(&cfg, SMALL_GRID.replace("trials = 6", "trials = 5000")).unwrap();
    let out = tmp.path().join("out");
    // Ctrl-C arrives shortly after the sweep starts.
    let stopper = std::thread::spawn(|| {
        std::thread::sleep(std::time::Duration::from_millis(150));
        infogive_cli::experiment::CANCELLED.store(true, Ordering::SeqCst);
    });
    assert_eq!(
        cli(&[
            "run",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "2"
        ]),
        infogive_cli::error::INTERRUPTED_EXIT_CODE,
        "an interrupted run exits as a shell reports an interrupted command"
    );
    stopper.join().unwrap();
    let summary = read_summary(&out);
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let finished = csv.lines().count() - 1;
    assert!(!out.join("log.mcap.tmp").exists());
    let msgs = read_mcap(&out.join("log.mcap"));
    let counts = topic_counts(&msgs);
    assert_eq!(
        counts.get("/infogive/summary").copied().unwrap_or(0),
        finished,
        "the log holds exactly the finished trials"
    );
    let rows: u64 = summary["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["trials"].as_u64().unwrap())
        .sum();
    assert_eq!(rows as usize, finished);
    assert!(finished < 10_000, "the sweep was not cut");
    assert_eq!(summary["cancelled"], true);

    // Interrupted again, this time before any trial finishes (the flag is still set): the
    // folder keeps the results above, file for file.
    let files = ["summary.json", "episodes.csv", "log.mcap", "table.md"];
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    let code = cli(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, infogive_cli::error::INTERRUPTED_EXIT_CODE);
    for (f, old) in files.iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), old, "{f} changed");
    }
    assert!(!out.join("log.mcap.tmp").exists());
}
