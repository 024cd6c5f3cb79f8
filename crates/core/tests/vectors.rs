//! The 200 reference cases of `data/core.json` (copied from the team's shared vectors):
//! T_H, Jeffrey's rule, weighted entropies, gain and score, each to 1e-9.

use infogive_core::prelude::*;
use serde_json::Value;

const TOL: f64 = 1e-9;

fn factors(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn every_reference_case_matches() {
    let text = include_str!("data/core.json");
    let doc: Value = serde_json::from_str(text).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 200);
    for (n, case) in cases.iter().enumerate() {
        let before = FactoredBelief::from_factors(&factors(&case["belief"]), "belief").unwrap();
        let weights = Weights::new(&factors(&case["weights"]), None).unwrap();
        let forward = SymmetricNoise::new(case["forward_epsilon"].as_f64().unwrap()).unwrap();
        let info = match &case["info"] {
            Value::Null => None,
            i => Some(Information::new(
                i["factor"].as_u64().unwrap() as usize,
                i["values"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap() as usize)
                    .collect(),
                "",
            )),
        };
        let marginal = case["marginal"].as_f64();
        if let (Some(i), Some(q)) = (&info, marginal) {
            let agent =
                FactoredBelief::from_factors(&factors(&case["agent_belief"]), "agent").unwrap();
            assert!((i.marginal(&agent) - q).abs() < TOL, "case {n}: marginal");
        }
        let after = human_update(&forward, &before, info.as_ref().zip(marginal));
        let expected = factors(&case["expected_after"]);
        for (k, row) in expected.iter().enumerate() {
            for (v, &p) in row.iter().enumerate() {
                assert!(
                    (after.factor(k)[v] - p).abs() < TOL,
                    "case {n}: after[{k}][{v}] = {} vs {p}",
                    after.factor(k)[v]
                );
            }
        }
        let s0 = weighted_entropy(&before, &weights);
        let s1 = weighted_entropy(&after, &weights);
        assert!(
            (s0 - case["expected_weighted_entropy_before"].as_f64().unwrap()).abs() < TOL,
            "case {n}: S before"
        );
        assert!(
            (s1 - case["expected_weighted_entropy_after"].as_f64().unwrap()).abs() < TOL,
            "case {n}: S after"
        );
        assert!(
            (s0 - s1 - case["expected_gain"].as_f64().unwrap()).abs() < TOL,
            "case {n}: gain"
        );
        let params: ScoreParams = ScoreParams {
            f: serde_json::from_value(case["score"]["f"].clone()).unwrap(),
            threshold: case["score"]["threshold"].as_f64().unwrap(),
            below_threshold: case["score"]["below_threshold"].as_f64().unwrap(),
            null: case["score"]["null"].as_f64().unwrap(),
            repeat_penalty: 0.0,
        };
        let score = EntropyScore::new(weights, params).unwrap();
        let got = score.score(&ScoreInput {
            before: before.as_flat(),
            after: after.as_flat(),
            given: info.is_some(),
            previous_given: false,
        });
        let want = case["expected_score"].as_f64().unwrap();
        assert!(
            (got - want).abs() < TOL * want.abs().max(1.0),
            "case {n}: score {got} vs {want}"
        );
    }
}
