//! `GridConfig`: serde defaults, unknown keys, validation messages; `with_objects` checks.

use infogive_sim::gridworld::{GridConfig, GridDomain, GridError};
use serde::Deserialize;
use serde::de::value::{Error as DeError, MapDeserializer, SeqDeserializer};
use serde::de::{Deserializer, IntoDeserializer, Visitor};
use serde::forward_to_deserialize_any;

/// A tiny self-describing value, enough to feed a config through serde without a format crate.
#[derive(Clone)]
enum V {
    U(u64),
    F(f64),
    B(bool),
    A(Vec<u64>),
}

struct VD(V);

impl<'de> IntoDeserializer<'de, DeError> for V {
    type Deserializer = VD;
    fn into_deserializer(self) -> VD {
        VD(self)
    }
}

impl<'de> Deserializer<'de> for VD {
    type Error = DeError;
    fn deserialize_any<W: Visitor<'de>>(self, visitor: W) -> Result<W::Value, DeError> {
        match self.0 {
            V::U(x) => visitor.visit_u64(x),
            V::F(x) => visitor.visit_f64(x),
            V::B(x) => visitor.visit_bool(x),
            V::A(xs) => SeqDeserializer::new(xs.into_iter()).deserialize_any(visitor),
        }
    }
    forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map struct enum identifier ignored_any
    }
}

fn parse(entries: &[(&'static str, V)]) -> Result<GridConfig, DeError> {
    GridConfig::deserialize(MapDeserializer::new(entries.iter().cloned()))
}

#[test]
fn defaults_fill_everything_but_n_and_m() {
    let c = parse(&[("n", V::U(4)), ("m", V::U(5))]).unwrap();
    assert_eq!(c, GridConfig::new(4, 5));
    assert_eq!(c.k_types, 4);
    assert_eq!(c.start, [0, 0]);
    assert_eq!(c.detect_false_positive, 0.0);
    assert_eq!(c.detect_false_negative, 0.0);
    assert!(c.empty_value);
    c.validate().unwrap();
}

#[test]
fn every_key_parses() {
    let c = parse(&[
        ("n", V::U(6)),
        ("m", V::U(5)),
        ("k_types", V::U(3)),
        ("start", V::A(vec![2, 5])),
        ("detect_false_positive", V::F(0.1)),
        ("detect_false_negative", V::F(0.2)),
        ("empty_value", V::B(true)),
    ])
    .unwrap();
    assert_eq!(c.k_types, 3);
    assert_eq!(c.start, [2, 5]);
    assert_eq!(c.detect_false_negative, 0.2);
    c.validate().unwrap();
}

#[test]
fn unknown_and_missing_keys_are_rejected() {
    let err = parse(&[("n", V::U(4)), ("m", V::U(1)), ("k", V::U(4))]).unwrap_err();
    assert!(err.to_string().contains("unknown field `k`"), "{err}");
    let err = parse(&[("n", V::U(4))]).unwrap_err();
    assert!(err.to_string().contains("missing field `m`"), "{err}");
}

#[test]
fn start_needs_exactly_two_coordinates() {
    for coords in [vec![1, 1, 1], vec![1], vec![]] {
        let n = coords.len();
        let err = parse(&[("n", V::U(4)), ("m", V::U(1)), ("start", V::A(coords))]).unwrap_err();
        assert!(
            err.to_string()
                .contains(&format!("start has {n} coordinates, allowed: exactly 2")),
            "{err}"
        );
    }
}

fn message(c: &GridConfig) -> String {
    c.validate().unwrap_err().to_string()
}

#[test]
fn validation_names_the_key_and_range() {
    assert_eq!(
        message(&GridConfig::new(6, 40)),
        "m = 40 is out of range, allowed: 1..=36 (n²)"
    );
    assert_eq!(
        message(&GridConfig::new(4, 0)),
        "m = 0 is out of range, allowed: 1..=16 (n²)"
    );
    assert_eq!(
        message(&GridConfig::new(0, 1)),
        "n = 0 is out of range, allowed: 1..=64"
    );
    let mut c = GridConfig::new(4, 1);
    c.k_types = 0;
    assert_eq!(message(&c), "k_types = 0 is out of range, allowed: 1..=255");
    // The human's belief is bounded: 40² cells × 5 values = 8000 pass, 41² × 5 do not, and
    // more types shrink the largest grid.
    GridConfig::new(40, 1).validate().unwrap();
    assert_eq!(
        message(&GridConfig::new(41, 1)),
        "n = 41 is out of range, allowed: at most 40 with k_types = 4 (n² × 5 values per cell \
         must be at most 8192, else the human's belief exhausts memory)"
    );
    let mut c = GridConfig::new(8, 1);
    c.k_types = 255;
    assert!(
        message(&c).starts_with("n = 8 is out of range, allowed: at most 5 with k_types = 255")
    );
    let mut c = GridConfig::new(4, 1);
    c.start = [4, 0];
    assert_eq!(
        message(&c),
        "start = [4, 0] is out of range, allowed: each coordinate in 0..=3 (n − 1)"
    );
    for (fp, fnr, key) in [
        (1.0, 0.0, "detect_false_positive = 1 "),
        (-0.1, 0.0, "detect_false_positive = -0.1 "),
        (0.0, f64::NAN, "detect_false_negative = NaN "),
    ] {
        let mut c = GridConfig::new(4, 1);
        c.detect_false_positive = fp;
        c.detect_false_negative = fnr;
        let m = message(&c);
        assert!(m.starts_with(key) && m.ends_with("allowed: [0, 1)"), "{m}");
    }
    let mut c = GridConfig::new(4, 1);
    c.detect_false_positive = 0.5;
    c.detect_false_negative = 0.5;
    assert!(message(&c).starts_with("detect_false_positive + detect_false_negative = 1 "));
    assert!(matches!(
        c.validate(),
        Err(GridError::OutOfRange {
            name: "detect_false_positive + detect_false_negative",
            ..
        })
    ));
}

#[test]
fn without_empty_every_cell_holds_an_object() {
    let mut c = GridConfig::new(2, 3);
    c.empty_value = false;
    assert_eq!(
        message(&c),
        "m = 3 is out of range, allowed: exactly 4 (n²: with empty_value = false every cell holds an object)"
    );
    c.m = 4;
    c.validate().unwrap();
    c.k_types = 1;
    assert!(message(&c).starts_with("k_types = 1 is out of range, allowed: 2..=255"));
}

#[test]
fn domains_reject_bad_configs_and_object_lists() {
    assert!(GridDomain::new(GridConfig::new(3, 10), 0).is_err());
    let c = GridConfig::new(3, 2);
    let err = |objects| {
        GridDomain::with_objects(c.clone(), objects)
            .unwrap_err()
            .to_string()
    };
    assert_eq!(err(vec![((0, 0), 0)]), "objects: 1 objects given, m = 2");
    assert!(err(vec![((0, 0), 0), ((0, 0), 1)]).contains("two objects at (0, 0)"));
    assert!(err(vec![((0, 0), 0), ((3, 0), 1)]).contains("cell (3, 0) is off the grid"));
    assert!(err(vec![((0, 0), 0), ((1, 0), 4)]).contains("type index 4 at (1, 0) is out of range"));
    GridDomain::with_objects(c, vec![((0, 0), 0), ((1, 0), 3)]).unwrap();
}
