//! The Foxglove scene messages validate against the vendored `foxglove.SceneUpdate` JSON
//! Schema, and the top view writes an SVG and a PNG.

use infogive_cli::scene::{
    MAX_PARTICLES_PER_OBJECT, SCENE_SCHEMA_NAME, SceneUpdate, scene_schema_json, scene_update,
};
use infogive_cli::topview::{draw_top_view, register_fonts};
use infogive_core::domain::Domain;
use infogive_sim::zones::{VisualState, ZonesConfig, ZonesDomain};
use serde_json::{Value, json};

fn validator() -> jsonschema::Validator {
    let schema: Value = serde_json::from_str(scene_schema_json()).expect("schema is JSON");
    assert_eq!(schema["title"], SCENE_SCHEMA_NAME);
    jsonschema::validator_for(&schema).expect("the vendored schema compiles")
}

fn assert_valid(v: &jsonschema::Validator, msg: &Value) {
    let errors: Vec<String> = v
        .iter_errors(msg)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(errors.is_empty(), "schema errors: {errors:#?}");
}

fn uniform_human(m: usize, n: usize) -> Vec<Vec<f64>> {
    vec![vec![1.0 / n as f64; n]; m]
}

/// The visual states of a real episode: the start, and after each of the first `steps`
/// actions of the domain's own plan (replanning when the plan runs out or is violated).
fn episode_states(seed: u64, steps: usize) -> (ZonesDomain, Vec<VisualState>) {
    let mut domain = ZonesDomain::new(ZonesConfig::default(), seed).unwrap();
    let mut belief = domain.initial_belief();
    let mut states = vec![domain.visual_state(&belief)];
    'outer: while states.len() <= steps && !domain.is_done() {
        for action in domain.plan_actions(&belief) {
            let predicted = domain.predict(&belief, &action);
            let outcome = domain.execute(&action).unwrap();
            belief = domain.update(&belief, &action, &outcome.observation);
            states.push(domain.visual_state(&belief));
            if states.len() > steps || domain.is_done() {
                break 'outer;
            }
            if domain.violates(&predicted, &outcome.observation) {
                break;
            }
        }
    }
    (domain, states)
}

#[test]
fn every_scene_message_validates() {
    let v = validator();
    let (domain, states) = episode_states(1, 12);
    assert!(states.len() >= 5, "the episode ran a few actions");
    let (m, n) = (domain.config().n_objects, domain.config().n_zones);
    for (t, state) in states.iter().enumerate() {
        // A human belief that sharpens over time, so bars and texts change.
        let mut human = uniform_human(m, n);
        for (o, row) in human.iter_mut().enumerate() {
            let z = (o + t) % n;
            for (k, p) in row.iter_mut().enumerate() {
                *p = if k == z { 0.6 } else { 0.4 / (n - 1) as f64 };
            }
        }
        let msg = scene_update(state, &human, t as u64 * 1_500_000_000);
        let value = serde_json::to_value(&msg).unwrap();
        assert_valid(&v, &value);
        // Round trip through our own types.
        let back: SceneUpdate = serde_json::from_value(value.clone()).unwrap();
        assert_eq!(back, msg);
        // Timestamps from the simulated time.
        let e0 = &value["entities"][0];
        assert_eq!(
            e0["timestamp"],
            json!({"sec": t as u64 * 3 / 2, "nsec": (t % 2) * 500_000_000})
        );
        assert_eq!(e0["frame_id"], "world");
    }
}

#[test]
fn scene_contents_and_size() {
    let (domain, states) = episode_states(3, 0);
    let state = &states[0];
    let (m, n) = (domain.config().n_objects, domain.config().n_zones);
    let msg = scene_update(state, &uniform_human(m, n), 0);
    let ids: Vec<&str> = msg.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "tables",
            "objects",
            "robot",
            "view_cone",
            "reach_cone",
            "particles",
            "human_belief"
        ]
    );
    let by_id = |id: &str| msg.entities.iter().find(|e| e.id == id).unwrap();
    assert_eq!(by_id("tables").cubes.len(), 2 * n);
    assert_eq!(by_id("objects").cubes.len(), m);
    assert_eq!(by_id("human_belief").cubes.len(), m * n);
    assert_eq!(by_id("human_belief").texts.len(), n);
    let particles = by_id("particles");
    assert_eq!(particles.lines.len(), m);
    for line in &particles.lines {
        assert_eq!(line.points.len(), 2 * MAX_PARTICLES_PER_OBJECT);
    }
    // Enums are integers.
    let value = serde_json::to_value(&msg).unwrap();
    assert_eq!(value["entities"][5]["lines"][0]["type"], json!(2));
    let bytes = serde_json::to_vec(&msg).unwrap().len();
    eprintln!("scene message: {bytes} bytes of JSON");
    assert!(bytes < 60_000, "a scene message is compact: {bytes} bytes");
    // No human belief: no bars, still valid.
    let empty = serde_json::to_value(scene_update(state, &[], 0)).unwrap();
    assert_valid(&validator(), &empty);
}

#[test]
fn broken_messages_fail_validation() {
    let v = validator();
    let (domain, states) = episode_states(2, 0);
    let (m, n) = (domain.config().n_objects, domain.config().n_zones);
    let good = serde_json::to_value(scene_update(&states[0], &uniform_human(m, n), 7)).unwrap();
    assert!(v.is_valid(&good));

    let mut wrong_enum = good.clone();
    wrong_enum["entities"][5]["lines"][0]["type"] = json!(7);
    assert!(!v.is_valid(&wrong_enum), "line type 7 is no LineType");

    let mut string_enum = good.clone();
    string_enum["entities"][5]["lines"][0]["type"] = json!("LINE_LIST");
    assert!(!v.is_valid(&string_enum), "enums are integers, not names");

    let mut missing = good.clone();
    missing["entities"][0]
        .as_object_mut()
        .unwrap()
        .remove("models");
    assert!(!v.is_valid(&missing), "models is required");

    let mut bad_nsec = good.clone();
    bad_nsec["entities"][1]["timestamp"]["nsec"] = json!(1_000_000_000u64);
    assert!(!v.is_valid(&bad_nsec), "nsec is below 1e9");

    let mut bad_color = good;
    bad_color["entities"][1]["cubes"][0]["color"] = json!({"r": 1.0, "g": 0.0, "b": 0.0});
    assert!(!v.is_valid(&bad_color), "alpha is required");
}

#[test]
fn top_view_writes_svg_and_png() {
    register_fonts();
    register_fonts(); // idempotent
    let (_domain, states) = episode_states(1, 6);
    let dir = tempfile::tempdir().unwrap();
    for (i, state) in [&states[0], states.last().unwrap()].into_iter().enumerate() {
        let svg = dir.path().join(format!("top{i}.svg"));
        let png = dir.path().join(format!("top{i}.png"));
        draw_top_view(state, &svg, &png).unwrap();
        let svg_text = std::fs::read_to_string(&svg).unwrap();
        assert!(svg_text.contains("<svg"), "an SVG document");
        assert!(svg_text.contains("Z1"), "zone labels are drawn as text");
        let png_bytes = std::fs::read(&png).unwrap();
        assert!(png_bytes.len() > 1000);
        assert_eq!(&png_bytes[..8], b"\x89PNG\r\n\x1a\n");
        if let Ok(out) = std::env::var("INFOGIVE_TOPVIEW_OUT") {
            std::fs::copy(&png, format!("{out}/top{i}.png")).unwrap();
            std::fs::copy(&svg, format!("{out}/top{i}.svg")).unwrap();
        }
    }
}

#[test]
fn ten_zones_scene_and_top_view() {
    let config = ZonesConfig {
        n_zones: 10,
        n_objects: 10,
        ..ZonesConfig::default()
    };
    let mut domain = ZonesDomain::new(config, 5).unwrap();
    let belief = domain.initial_belief();
    let state = domain.visual_state(&belief);
    let msg = serde_json::to_value(scene_update(&state, &uniform_human(10, 10), 42)).unwrap();
    assert_valid(&validator(), &msg);
    let dir = tempfile::tempdir().unwrap();
    let (svg, png) = (dir.path().join("ten.svg"), dir.path().join("ten.png"));
    draw_top_view(&state, &svg, &png).unwrap();
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    if let Ok(out) = std::env::var("INFOGIVE_TOPVIEW_OUT") {
        std::fs::copy(&png, format!("{out}/ten.png")).unwrap();
    }
}
