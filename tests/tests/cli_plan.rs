//! `infogive fig2`, `infogive plan PROBLEM.json`, and Figure 2 in the real gridworld.

mod common;
use common::{cli, read_mcap};
use serde_json::{Value, json};

#[test]
fn figure_2_does_not_send_not_at_t3_and_log_sends_at_least_as_often_as_square() {
    let runs = infogive_cli::fig2::figure2().unwrap();
    assert_eq!(runs.len(), 3);
    for run in &runs {
        assert!(
            run.steps
                .iter()
                .all(|s| s.info.as_deref() != Some("NotAt(T3, L)")),
            "{:?}",
            run.f
        );
    }
    let given = |name: &str| {
        runs.iter()
            .find(|r| r.f.name() == name)
            .unwrap()
            .infos_given
    };
    assert!(given("log") >= given("square"));
    assert!(
        given("log") > given("square"),
        "log should transmit more often here"
    );
    // The --json form runs too (the 0.03 gain NotAt(T3, L) would have had is checked in
    // crates/core/tests/properties.rs).
    assert_eq!(cli(&["fig2", "--json"]), 0);
}

fn problem() -> Value {
    json!({
        "weights": [[10.0, 5.0, 1.0, 1.0]],
        "score": {"f": "log"},
        "forward_epsilon": 0.0,
        "start_belief": [[0.25, 0.25, 0.25, 0.25]],
        "agent_belief_trajectory": [[[0.0, 0.3333333333333333, 0.3333333333333333, 0.3333333333333334]], [[0.0, 0.0, 0.5, 0.5]], [[0.0, 0.0, 0.0, 1.0]]],
        "info_space": [
            {"factor": 0, "values": [0], "text": "At(T1, L)"}, {"factor": 0, "values": [1, 2, 3], "text": "NotAt(T1, L)"},
            {"factor": 0, "values": [1]}, {"factor": 0, "values": [0, 2, 3]},
            {"factor": 0, "values": [2]}, {"factor": 0, "values": [0, 1, 3]},
            {"factor": 0, "values": [3], "text": "At(T4, L)"}, {"factor": 0, "values": [0, 1, 2]}
        ],
        "mode": "exact"
    })
}

#[test]
fn plan_json_round_trip() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("p.json");
    std::fs::write(&p, problem().to_string()).unwrap();
    let out = tmp.path().join("plan.json");
    assert_eq!(
        cli(&["plan", p.to_str().unwrap(), "--out", out.to_str().unwrap()]),
        0
    );
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let infos = plan["planned_info"].as_array().unwrap();
    assert_eq!(infos.len(), 3);
    assert_eq!(infos[0]["text"], "NotAt(T1, L)");
    assert_eq!(infos[2]["text"], "At(T4, L)");
    assert!(plan["planned_score"].as_f64().unwrap() > 2.0);
    for k in ["nodes", "edges", "merged", "pruned", "runtime_s"] {
        assert!(plan["stats"][k].is_number(), "{k}");
    }
}

#[test]
fn malformed_problems_exit_2_and_say_what_and_where() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cases: Vec<(Value, &str)> = Vec::new();
    let mut p = problem();
    p["start_belief"] = json!([[0.5, 0.5, 0.5, 0.5]]);
    cases.push((p, "start_belief"));
    let mut p = problem();
    p["info_space"][3]["factor"] = json!(4);
    cases.push((p, "info_space[3]"));
    let mut p = problem();
    p["agent_belief_trajectory"][1] = json!([[0.5, 0.5]]);
    cases.push((p, "agent_belief_trajectory[1]"));
    let mut p = problem();
    p["mode"] = json!("greedy");
    cases.push((p, "mode"));
    let mut p = problem();
    p["surprise"] = json!(1);
    cases.push((p, "surprise"));
    for (n, (p, what)) in cases.into_iter().enumerate() {
        let path = tmp.path().join(format!("bad{n}.json"));
        std::fs::write(&path, p.to_string()).unwrap();
        let err = infogive_cli::problem::solve_json(&std::fs::read_to_string(&path).unwrap())
            .unwrap_err();
        assert!(
            format!("{err:#}").contains(what),
            "{err:#} does not name {what}"
        );
        assert_eq!(infogive_cli::error::exit_code(&err), 2);
        assert_eq!(cli(&["plan", path.to_str().unwrap()]), 2);
    }
    assert_eq!(cli(&["plan", "/nonexistent/problem.json"]), 2);
}

/// `plan_command` on `problem` (a path, or written to a file first) and `--out`; the error's
/// message and exit code, or `None` on success.
fn plan_err(problem: &std::path::Path, out: Option<&std::path::Path>) -> Option<(String, i32)> {
    infogive_cli::plan_cmd::plan_command(problem, out)
        .err()
        .map(|e| (format!("{e:#}"), infogive_cli::error::exit_code(&e)))
}

fn names_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn plan_out_must_be_a_regular_file_or_a_new_name_in_an_existing_directory() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let p = dir.join("p.json");
    std::fs::write(&p, problem().to_string()).unwrap();
    // A directory: exit 2, named, nothing left beside it.
    let sub = dir.join("adir");
    std::fs::create_dir(&sub).unwrap();
    let (msg, code) = plan_err(&p, Some(&sub)).unwrap();
    assert_eq!(code, 2, "{msg}");
    assert!(msg.contains("adir") && msg.contains("directory"), "{msg}");
    assert!(sub.is_dir());
    assert_eq!(names_in(dir), ["adir", "p.json"]);
    // A special file (a socket here; /dev/full in the review) is not replaced.
    let sock = dir.join("sock");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    let (msg, code) = plan_err(&p, Some(&sock)).unwrap();
    assert_eq!(code, 2, "{msg}");
    assert!(msg.contains("not a regular file"), "{msg}");
    assert!(
        std::fs::symlink_metadata(&sock)
            .unwrap()
            .file_type()
            .is_socket()
    );
    // A missing parent directory.
    let (msg, code) = plan_err(&p, Some(&dir.join("nodir/x.json"))).unwrap();
    assert_eq!(code, 2, "{msg}");
    assert!(
        msg.contains("nodir") && msg.contains("does not exist"),
        "{msg}"
    );
    // The problem file itself.
    let (msg, code) = plan_err(&p, Some(&p)).unwrap();
    assert_eq!(code, 2, "{msg}");
    assert!(msg.contains("problem file"), "{msg}");
    assert_eq!(std::fs::read_to_string(&p).unwrap(), problem().to_string());
    // Checked before the problem is even read: a bad --out wins over a bad problem.
    let (msg, code) = plan_err(&dir.join("nope.json"), Some(&sub)).unwrap();
    assert_eq!(code, 2);
    assert!(msg.starts_with("--out"), "{msg}");
    assert_eq!(
        cli(&["plan", p.to_str().unwrap(), "--out", sub.to_str().unwrap()]),
        2
    );
    // A regular file is replaced whole, keeps its permissions, and no temporary stays.
    use std::os::unix::fs::PermissionsExt;
    let out = dir.join("plan.json");
    std::fs::write(&out, "old").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o640)).unwrap();
    assert_eq!(plan_err(&p, Some(&out)), None);
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(plan["planned_score"].is_number());
    let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
    assert_eq!(names_in(dir), ["adir", "p.json", "plan.json", "sock"]);
}

#[test]
fn unreadable_problems_exit_2_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (msg, code) = plan_err(&dir.join("nope.json"), None).unwrap();
    assert_eq!(code, 2);
    assert!(
        msg.contains("nope.json") && msg.contains("os error 2"),
        "{msg}"
    );
    let (msg, code) = plan_err(dir, None).unwrap();
    assert_eq!(code, 2);
    assert!(msg.contains("is a directory"), "{msg}");
    let bin = dir.join("bin.json");
    std::fs::write(&bin, b"\xff\xfe{}").unwrap();
    let (msg, code) = plan_err(&bin, None).unwrap();
    assert_eq!(code, 2);
    assert!(
        msg.contains("bin.json") && msg.contains("not valid UTF-8"),
        "{msg}"
    );
    assert_eq!(cli(&["plan", bin.to_str().unwrap()]), 2);
    // What `plan -` reads from stdin: a directory (`plan - < dir`) and invalid UTF-8.
    use infogive_cli::plan_cmd::read_problem_from;
    let err = read_problem_from(std::fs::File::open(dir).unwrap(), "stdin").unwrap_err();
    assert_eq!(infogive_cli::error::exit_code(&err), 2);
    assert!(format!("{err:#}").contains("os error 21"), "{err:#}");
    let err = read_problem_from(&b"\xff{}"[..], "stdin").unwrap_err();
    assert_eq!(infogive_cli::error::exit_code(&err), 2);
    assert!(format!("{err:#}").contains("not valid UTF-8"), "{err:#}");
}

/// Solves `p`; on an error, its exit code must be 2 and its message must name `what`.
fn expect_bad(p: &Value, what: &str) {
    match infogive_cli::problem::solve_json(&p.to_string()) {
        Ok(plan) => panic!("{what}: planned {:?}", plan.planned_score),
        Err(err) => {
            assert_eq!(infogive_cli::error::exit_code(&err), 2, "{err:#}");
            assert!(
                format!("{err:#}").contains(what),
                "{err:#} does not name {what}"
            );
        }
    }
}

#[test]
fn beam_width_and_max_nodes_are_bounded() {
    for (mode, key, value, what) in [
        (
            "pruned",
            "beam_width",
            json!(1_000_000_000u64),
            "allowed: 1..=100000",
        ),
        (
            "pruned",
            "beam_width",
            json!(100_001),
            "beam_width = 100001",
        ),
        ("pruned", "beam_width", json!(0), "beam_width = 0"),
        (
            "exact",
            "max_nodes",
            json!(1_000_000_000_000u64),
            "max_nodes = 1000000000000",
        ),
        ("exact", "max_nodes", json!(0), "max_nodes = 0"),
        // Checked even where the mode does not use them.
        ("pruned", "max_nodes", json!(0), "max_nodes = 0"),
        (
            "pruned",
            "max_nodes",
            json!(99_999_999_999_999u64),
            "max_nodes = 99999999999999",
        ),
        ("exact", "beam_width", json!(0), "beam_width = 0"),
    ] {
        let mut p = problem();
        p["mode"] = json!(mode);
        p[key] = value;
        expect_bad(&p, what);
    }
    let mut p = problem();
    p["mode"] = json!("pruned");
    p["beam_width"] = json!(100_000);
    assert!(infogive_cli::problem::solve_json(&p.to_string()).is_ok());
}

#[test]
fn the_search_memory_is_bounded_by_the_problem_size() {
    // 700 informations and one timestep: cheap to plan, but a beam of 100000 nodes with 701
    // candidate edges each would not fit the 4 GiB estimate.
    let mut p = problem();
    p["agent_belief_trajectory"] = json!([[[0.0, 0.0, 0.5, 0.5]]]);
    p["info_space"] = json!(vec![json!({"factor": 0, "values": [0]}); 700]);
    p["mode"] = json!("pruned");
    p["beam_width"] = json!(100_000);
    expect_bad(
        &p,
        "beam_width = 100000 is out of range for this problem, allowed: 1..=",
    );
    p["mode"] = json!("exact");
    p["max_nodes"] = json!(1_000_000);
    expect_bad(&p, "max_nodes = 1000000 is out of range for this problem");
    // Without max_nodes the default is lowered to fit, and this small search succeeds.
    p.as_object_mut().unwrap().remove("max_nodes");
    assert!(infogive_cli::problem::solve_json(&p.to_string()).is_ok());
    // The informations' value masks: 16385 informations on a factor of 16384 values.
    let n = 16_384;
    let mut p = problem();
    p["weights"] = json!([vec![1.0; n]]);
    p["start_belief"] = json!([vec![1.0 / n as f64; n]]);
    let mut one = vec![0.0; n];
    one[0] = 1.0;
    p["agent_belief_trajectory"] = json!([[one]]);
    p["info_space"] = json!(vec![json!({"factor": 0, "values": [0]}); n + 1]);
    expect_bad(&p, "info_space: 16385 informations need 268451840 bytes");
}

#[test]
fn scores_and_weights_too_large_for_a_finite_total_exit_2() {
    for (field, value) in [
        ("null", 1e308),
        ("null", -1e101),
        ("threshold", 1e101),
        ("below_threshold", -1e308),
        ("repeat_penalty", 1e200),
    ] {
        let mut p = problem();
        p["score"][field] = json!(value);
        expect_bad(&p, &format!("score.{field}"));
    }
    let mut p = problem();
    p["weights"] = json!([[1e308, 1e308, 1e308, 1e308]]);
    expect_bad(
        &p,
        "weights: factor 0, value 0 is 1e308, allowed: a finite number in [0, 1e100]",
    );
    // Each within 1e100, but their product is not: with f = square the total would be inf.
    let mut p = problem();
    p["score"]["f"] = json!("square");
    p["weights"] = json!([[1e100, 1e100, 1e100, 1e100]]);
    p["factor_weights"] = json!([1e100]);
    expect_bad(&p, "weights × factor_weights: factor 0, value 0");
    // At the bounds the plan's total is finite, and is written as a number.
    let mut p = problem();
    p["score"] = json!({"f": "square", "null": 1e100, "below_threshold": -1e100});
    p["weights"] = json!([[1e100, 1e100, 1e100, 1e100]]);
    let plan = infogive_cli::problem::solve_json(&p.to_string()).unwrap();
    assert!(plan.planned_score.is_finite());
    let text = serde_json::to_string(&plan).unwrap();
    let back: Value = serde_json::from_str(&text).unwrap();
    assert!(back["planned_score"].is_number(), "{text}");
}

/// docs/RESULTS.md's claim for Figure 2 in the real gridworld: over `experiments/fig2.toml`'s
/// 20 trials per f, no trial transmits `NotAt(T3, ·)`, and log transmits at least as often
/// as square.
#[test]
fn the_fig2_experiment_never_transmits_not_at_t3() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/../experiments/fig2.toml");
    let out = tmp.path().join("fig2");
    assert_eq!(cli(&["run", cfg, "--out", out.to_str().unwrap()]), 0);
    let mut given: std::collections::BTreeMap<String, usize> = Default::default();
    let mut row = String::new();
    let mut steps = 0;
    for (topic, _, m) in read_mcap(&out.join("log.mcap")) {
        match topic.as_str() {
            // Each episode's steps follow its episode message.
            "/infogive/episode" => row = m["row"].as_str().unwrap().to_string(),
            "/infogive/step" => {
                steps += 1;
                let n = given.entry(row.clone()).or_default();
                if let Some(text) = m["info"]["text"].as_str() {
                    assert!(!text.starts_with("NotAt(T3"), "{row}: {m}");
                    *n += 1;
                }
            }
            _ => {}
        }
    }
    assert!(steps >= 60, "{steps} steps logged");
    let of = |f: &str| {
        given
            .iter()
            .find(|(label, _)| label.ends_with(&format!("f={f}")))
            .map(|(_, &n)| n)
            .unwrap_or_else(|| panic!("no f={f} row in {given:?}"))
    };
    assert!(of("log") >= of("square"), "{given:?}");
}
