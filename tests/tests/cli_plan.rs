//! `infogive fig2` and `infogive plan PROBLEM.json`.

mod common;
use common::cli;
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
    // The gain NotAt(T3, L) would have had from the uniform belief is about 0.03.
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
