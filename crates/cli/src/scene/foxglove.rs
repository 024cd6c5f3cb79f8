//! Foxglove's `foxglove.SceneUpdate` message and the types it is made of, as serde structs
//! whose field names and required fields are those of the vendored JSON Schema
//! (`schemas/foxglove.SceneUpdate.json`); enums are integers there, so they serialize as such.

use super::{FRAME_ID, v3};
use infogive_sim::zones::SensorPose;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

const SCENE_SCHEMA: &str = include_str!("../../schemas/foxglove.SceneUpdate.json");

/// The JSON Schema of `foxglove.SceneUpdate` (from `@foxglove/schemas` 2.1.0, unchanged),
/// for an MCAP schema record with `encoding = "jsonschema"`.
pub fn scene_schema_json() -> &'static str {
    SCENE_SCHEMA
}

/// `time`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Timestamp {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, 0..=999 999 999.
    pub nsec: u32,
}

impl Timestamp {
    /// The time `ns` nanoseconds after zero.
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `duration`: seconds and nanoseconds (zero: forever).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i64,
    /// Nanoseconds, 0..=999 999 999.
    pub nsec: u32,
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `foxglove.Point3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point3 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// z, metres.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Self = Self {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A rotation by `yaw` radians about z.
    pub fn from_yaw(yaw: f64) -> Self {
        let h = yaw / 2.0;
        Self {
            x: 0.0,
            y: 0.0,
            z: h.sin(),
            w: h.cos(),
        }
    }

    /// The rotation whose matrix has columns `x`, `y`, `z` (an orthonormal right-handed frame).
    pub fn from_axes(x: [f64; 3], y: [f64; 3], z: [f64; 3]) -> Self {
        // Shepperd's method on R = [x y z].
        let (m00, m11, m22) = (x[0], y[1], z[2]);
        let trace = m00 + m11 + m22;
        let q = if trace > 0.0 {
            let s = (trace + 1.0).sqrt() * 2.0;
            [
                (y[2] - z[1]) / s,
                (z[0] - x[2]) / s,
                (x[1] - y[0]) / s,
                s / 4.0,
            ]
        } else if m00 > m11 && m00 > m22 {
            let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
            [
                s / 4.0,
                (y[0] + x[1]) / s,
                (z[0] + x[2]) / s,
                (y[2] - z[1]) / s,
            ]
        } else if m11 > m22 {
            let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
            [
                (y[0] + x[1]) / s,
                s / 4.0,
                (z[1] + y[2]) / s,
                (z[0] - x[2]) / s,
            ]
        } else {
            let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
            [
                (z[0] + x[2]) / s,
                (z[1] + y[2]) / s,
                s / 4.0,
                (x[1] - y[0]) / s,
            ]
        };
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        Self {
            x: q[0] / n,
            y: q[1] / n,
            z: q[2] / n,
            w: q[3] / n,
        }
    }

    /// The frame of a sensor pose with its x axis along `forward` (Foxglove's arrows point
    /// along +x), y to the left and z along `up`.
    pub fn from_sensor(pose: &SensorPose) -> Self {
        let left = [-pose.right[0], -pose.right[1], -pose.right[2]];
        Self::from_axes(pose.forward, left, pose.up)
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// No translation, no rotation.
    pub const IDENTITY: Self = Self {
        position: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        orientation: Quaternion::IDENTITY,
    };

    /// At `p` (rounded, see [`round_m`](super::round_m)), with orientation `q`.
    pub fn at(p: [f64; 3], q: Quaternion) -> Self {
        Self {
            position: v3(p),
            orientation: q,
        }
    }
}

/// `foxglove.Color`, components in 0..=1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (1 opaque).
    pub a: f64,
}

impl Color {
    /// From 8-bit RGB and an alpha in 0..=1.
    pub fn rgb8(rgb: [u8; 3], a: f64) -> Self {
        let c = |v: u8| (f64::from(v) / 255.0 * 1000.0).round() / 1000.0;
        Self {
            r: c(rgb[0]),
            g: c(rgb[1]),
            b: c(rgb[2]),
            a,
        }
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.ArrowPrimitive`: an arrow along the pose's +x axis from its tail.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArrowPrimitive {
    /// Tail position and orientation.
    pub pose: Pose,
    /// Shaft length, metres.
    pub shaft_length: f64,
    /// Shaft diameter, metres.
    pub shaft_diameter: f64,
    /// Head length, metres.
    pub head_length: f64,
    /// Head diameter, metres.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Edge lengths, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along x, y, z, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`: flat faces perpendicular to the pose's z axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Bounding box size, metres.
    pub size: Vector3,
    /// Bottom face diameter as a fraction of the box, 0..=1.
    pub bottom_scale: f64,
    /// Top face diameter as a fraction of the box, 0..=1.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LineType`, an integer in the JSON form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum LineType {
    /// 0: connected segments 0-1, 1-2, …
    LineStrip = 0,
    /// 1: a closed polygon.
    LineLoop = 1,
    /// 2: separate segments 0-1, 2-3, …
    LineList = 2,
}

impl Serialize for LineType {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

impl<'de> Deserialize<'de> for LineType {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match u8::deserialize(d)? {
            0 => Ok(Self::LineStrip),
            1 => Ok(Self::LineLoop),
            2 => Ok(Self::LineList),
            v => Err(serde::de::Error::custom(format!(
                "line type {v} is out of range, allowed: 0 (LINE_STRIP), 1 (LINE_LOOP), 2 (LINE_LIST)"
            ))),
        }
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinePrimitive {
    /// How the points join.
    #[serde(rename = "type")]
    pub kind: LineType,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness (pixels when `scale_invariant`, else metres).
    pub thickness: f64,
    /// Thickness in screen pixels rather than metres.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Point3>,
    /// Colour of the whole line (ignored when `colors` is non-empty).
    pub color: Color,
    /// Per-point colours (empty: use `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: no indexing).
    pub indices: Vec<u32>,
}

/// `foxglove.TriangleListPrimitive`: every three points (or indices) one triangle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriangleListPrimitive {
    /// Origin of the points.
    pub pose: Pose,
    /// The vertices.
    pub points: Vec<Point3>,
    /// Colour of the whole mesh (ignored when `colors` is non-empty).
    pub color: Color,
    /// Per-vertex colours (empty: use `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: no indexing).
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextPrimitive {
    /// Centre of the text box.
    pub pose: Pose,
    /// Always face the camera.
    pub billboard: bool,
    /// Height of one line (pixels when `scale_invariant`, else metres).
    pub font_size: f64,
    /// `font_size` in screen pixels rather than metres.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// `foxglove.ModelPrimitive` (unused here; the schema requires the list).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelPrimitive {
    /// Origin of the model.
    pub pose: Pose,
    /// Scale per axis.
    pub scale: Vector3,
    /// Colour used when `override_color`.
    pub color: Color,
    /// Use `color` instead of the model's materials.
    pub override_color: bool,
    /// URL of the model file.
    pub url: String,
    /// Media type of `data`.
    pub media_type: String,
    /// The embedded model, base64.
    pub data: String,
}

/// `foxglove.SceneEntityDeletionType`, an integer in the JSON form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum SceneEntityDeletionType {
    /// 0: delete the entity with the given id.
    MatchingId = 0,
    /// 1: delete every entity on the topic.
    All = 1,
}

impl Serialize for SceneEntityDeletionType {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

impl<'de> Deserialize<'de> for SceneEntityDeletionType {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match u8::deserialize(d)? {
            0 => Ok(Self::MatchingId),
            1 => Ok(Self::All),
            v => Err(serde::de::Error::custom(format!(
                "deletion type {v} is out of range, allowed: 0 (MATCHING_ID), 1 (ALL)"
            ))),
        }
    }
}

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntityDeletion {
    /// Only matching entities older than this are deleted.
    pub timestamp: Timestamp,
    /// What to delete.
    #[serde(rename = "type")]
    pub kind: SceneEntityDeletionType,
    /// The id, for `MatchingId`.
    pub id: String,
}

/// `foxglove.SceneEntity`: a named group of primitives in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Timestamp,
    /// Frame of the primitives.
    pub frame_id: String,
    /// Identifier; a later entity with the same id replaces it.
    pub id: String,
    /// Lifetime (zero: until replaced or deleted).
    pub lifetime: Duration,
    /// Fixed in its frame rather than the display frame at `timestamp`.
    pub frame_locked: bool,
    /// Key-value metadata.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    pub arrows: Vec<ArrowPrimitive>,
    /// Cubes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangle lists.
    pub triangles: Vec<TriangleListPrimitive>,
    /// Texts.
    pub texts: Vec<TextPrimitive>,
    /// Models.
    pub models: Vec<ModelPrimitive>,
}

impl SceneEntity {
    /// An empty entity `id` in [`FRAME_ID`] at `timestamp`, living until replaced.
    pub fn new(id: &str, timestamp: Timestamp) -> Self {
        Self {
            timestamp,
            frame_id: FRAME_ID.to_string(),
            id: id.to_string(),
            lifetime: Duration::default(),
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.SceneUpdate`: deletions, then entities to add or replace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneUpdate {
    /// Entities to delete first.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}
