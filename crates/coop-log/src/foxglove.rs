//! Foxglove's well-known schemas, as JSON Schemas under Foxglove's exact names, and writers for
//! them: `foxglove.FrameTransforms` (the 3D panel's transform tree), `foxglove.Log` (the Log
//! panel) and `foxglove.SceneUpdate` (lines, boxes and arrows drawn in the 3D panel).
//!
//! The schemas follow Foxglove's published JSON Schemas (foxglove-sdk `schemas/jsonschema`):
//! timestamps are `{sec, nsec}`, translations `{x, y, z}`, rotations quaternions `{x, y, z, w}`.
//! Their numbers are written at f32 precision (shortest text of the f32 value; relative error
//! below 6e-8): they are for display, and it halves their size.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use serde::Serialize;
use serde_json::{json, Value};

use crate::signal::{json_string, write_f32, write_u64};
use crate::writer::{ChannelId, Logger};
use crate::LogError;

/// Schema name of a transform batch.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of one transform.
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
/// Schema name of a log message.
pub const LOG: &str = "foxglove.Log";
/// Schema name of a 3D scene update.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

/// Foxglove's `time` and `duration`: whole seconds (`sec`, its schema given) and nanoseconds.
fn sec_nsec_schema(title: &str, sec: Value, description: &str) -> Value {
    json!({
        "type": "object",
        "title": title,
        "properties": {
            "sec": sec,
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        },
        "description": description
    })
}

fn time_schema(description: &str) -> Value {
    sec_nsec_schema(
        "time",
        json!({"type": "integer", "minimum": 0}),
        description,
    )
}

fn duration_schema(description: &str) -> Value {
    sec_nsec_schema("duration", json!({"type": "integer"}), description)
}

/// An object of numbers, every one required: `fields` holds (name, description) pairs.
fn numbers_schema(title: &str, description: &str, fields: &[(&str, &str)]) -> Value {
    let properties: serde_json::Map<String, Value> = fields
        .iter()
        .map(|&(name, what)| {
            (
                name.to_string(),
                json!({"type": "number", "description": what}),
            )
        })
        .collect();
    let required: Vec<&str> = fields.iter().map(|&(name, _)| name).collect();
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required
    })
}

fn xyz_schema(title: &str, description: &str) -> Value {
    let fields = [
        ("x", "x coordinate"),
        ("y", "y coordinate"),
        ("z", "z coordinate"),
    ];
    numbers_schema(title, description, &fields)
}

fn quaternion_schema(description: &str) -> Value {
    let fields = [
        ("x", "x value"),
        ("y", "y value"),
        ("z", "z value"),
        ("w", "w value"),
    ];
    numbers_schema("foxglove.Quaternion", description, &fields)
}

fn color_schema(description: &str) -> Value {
    let fields = [
        ("r", "Red, 0 to 1"),
        ("g", "Green, 0 to 1"),
        ("b", "Blue, 0 to 1"),
        ("a", "Alpha, 0 to 1"),
    ];
    numbers_schema("foxglove.Color", description, &fields)
}

fn pose_schema(description: &str) -> Value {
    json!({
        "title": "foxglove.Pose",
        "description": description,
        "type": "object",
        "properties": {
            "position": xyz_schema("foxglove.Vector3", "Position in 3D space"),
            "orientation": quaternion_schema("Orientation in 3D space")
        },
        "required": ["position", "orientation"]
    })
}

/// JSON Schema of `foxglove.FrameTransform`.
pub fn frame_transform_schema() -> Value {
    json!({
        "title": FRAME_TRANSFORM,
        "description": "A transform between two reference frames in 3D space: the pose of the child frame in the parent frame (translation applied first, then rotation)",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of transform"),
            "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
            "child_frame_id": {"type": "string", "description": "Name of the child frame"},
            "translation": xyz_schema("foxglove.Vector3", "Position of the child frame's origin in the parent frame"),
            "rotation": quaternion_schema("Orientation of the child frame in the parent frame")
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
    })
}

/// JSON Schema of `foxglove.FrameTransforms` (an array of `foxglove.FrameTransform`).
pub fn frame_transforms_schema() -> Value {
    json!({
        "title": FRAME_TRANSFORMS,
        "description": "An array of FrameTransform messages",
        "type": "object",
        "properties": {
            "transforms": {
                "type": "array",
                "items": frame_transform_schema(),
                "description": "Array of transforms"
            }
        },
        "required": ["transforms"]
    })
}

/// JSON Schema of `foxglove.Log`.
pub fn log_schema() -> Value {
    let level = |title: &str, value: u8| json!({"title": title, "const": value});
    json!({
        "title": LOG,
        "description": "A log message",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of log message"),
            "level": {
                "title": "foxglove.LogLevel",
                "description": "Log level",
                "oneOf": [
                    level("UNKNOWN", 0), level("DEBUG", 1), level("INFO", 2),
                    level("WARNING", 3), level("ERROR", 4), level("FATAL", 5)
                ]
            },
            "message": {"type": "string", "description": "Log message"},
            "name": {"type": "string", "description": "Process or node name"},
            "file": {"type": "string", "description": "Filename"},
            "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"}
        },
        "required": ["timestamp", "level", "message", "name", "file", "line"]
    })
}

/// JSON Schema of `foxglove.SceneUpdate`, with the primitives this crate writes (lines and
/// cubes) spelled out; the other primitive arrays are present (always empty here) as arrays of
/// objects. The schema of a scene without arrows.
pub fn scene_update_schema() -> Value {
    scene_schema(false)
}

/// [`scene_update_schema`] with `foxglove.ArrowPrimitive` spelled out too: the schema of a scene
/// with arrow entities ([`SceneLayout::arrow`]).
pub fn scene_update_schema_with_arrows() -> Value {
    scene_schema(true)
}

/// JSON Schema of `foxglove.ArrowPrimitive`: the arrow's tail and orientation (it points along
/// the pose's +x), shaft and head lengths and diameters, colour.
fn arrow_schema() -> Value {
    json!({
        "title": "foxglove.ArrowPrimitive",
        "description": "A primitive representing an arrow",
        "type": "object",
        "properties": {
            "pose": pose_schema("Position of the arrow's tail and orientation of the arrow. Identity orientation means the arrow points in the +x direction."),
            "shaft_length": {"type": "number", "description": "Length of the arrow shaft"},
            "shaft_diameter": {"type": "number", "description": "Diameter of the arrow shaft"},
            "head_length": {"type": "number", "description": "Length of the arrow head"},
            "head_diameter": {"type": "number", "description": "Diameter of the arrow head"},
            "color": color_schema("Color of the arrow")
        },
        "required": ["pose", "shaft_length", "shaft_diameter", "head_length", "head_diameter", "color"]
    })
}

fn scene_schema(arrows: bool) -> Value {
    let any_array =
        |d: &str| json!({"type": "array", "items": {"type": "object"}, "description": d});
    let arrow_array = match arrows {
        true => {
            json!({"type": "array", "items": arrow_schema(), "description": "Arrow primitives"})
        }
        false => any_array("Arrow primitives"),
    };
    let line = json!({
        "title": "foxglove.LinePrimitive",
        "description": "A series of points connected by lines",
        "type": "object",
        "properties": {
            "type": {
                "title": "foxglove.LineType",
                "description": "Drawing primitive to use for lines",
                "oneOf": [
                    {"title": "LINE_STRIP", "const": 0},
                    {"title": "LINE_LOOP", "const": 1},
                    {"title": "LINE_LIST", "const": 2}
                ]
            },
            "pose": pose_schema("Origin of lines relative to reference frame"),
            "thickness": {"type": "number", "description": "Line thickness"},
            "scale_invariant": {"type": "boolean", "description": "Thickness in screen pixels (true) or in world units (false)"},
            "points": {"type": "array", "items": xyz_schema("foxglove.Point3", "A point in 3D space"), "description": "Points along the line"},
            "color": color_schema("Solid color of the whole line"),
            "colors": {"type": "array", "items": color_schema("Per-point color"), "description": "Per-point colors"},
            "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}, "description": "Indices into points and colors"}
        },
        "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"]
    });
    let cube = json!({
        "title": "foxglove.CubePrimitive",
        "description": "A cube or rectangular prism",
        "type": "object",
        "properties": {
            "pose": pose_schema("Position of the centre and orientation of the cube"),
            "size": xyz_schema("foxglove.Vector3", "Size of the cube along each axis"),
            "color": color_schema("Color of the cube")
        },
        "required": ["pose", "size", "color"]
    });
    let entity = json!({
        "title": "foxglove.SceneEntity",
        "description": "A visual element in a 3D scene",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of the entity"),
            "frame_id": {"type": "string", "description": "Frame of reference"},
            "id": {"type": "string", "description": "Identifier; replaces any prior entity on the topic with the same id"},
            "lifetime": duration_schema("Time after which the entity is removed; zero keeps it until replaced"),
            "frame_locked": {"type": "boolean", "description": "Whether the entity follows frame_id as it moves"},
            "metadata": {"type": "array", "items": {"title": "foxglove.KeyValuePair", "type": "object",
                "properties": {"key": {"type": "string"}, "value": {"type": "string"}}, "required": ["key", "value"]},
                "description": "Additional metadata"},
            "arrows": arrow_array,
            "cubes": {"type": "array", "items": cube, "description": "Cube primitives"},
            "spheres": any_array("Sphere primitives"),
            "cylinders": any_array("Cylinder primitives"),
            "lines": {"type": "array", "items": line, "description": "Line primitives"},
            "triangles": any_array("Triangle list primitives"),
            "texts": any_array("Text primitives"),
            "models": any_array("Model primitives")
        },
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows",
            "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"]
    });
    json!({
        "title": SCENE_UPDATE,
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {"type": "object"}, "description": "Scene entities to delete"},
            "entities": {"type": "array", "items": entity, "description": "Scene entities to add or replace"}
        },
        "required": ["deletions", "entities"]
    })
}

/// Foxglove's log levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[repr(u8)]
pub enum LogLevel {
    /// Unknown.
    Unknown = 0,
    /// Debug.
    Debug = 1,
    /// Information.
    Info = 2,
    /// Warning.
    Warning = 3,
    /// Error.
    Error = 4,
    /// Fatal.
    Fatal = 5,
}

/// Foxglove's `time`: seconds and nanoseconds since the epoch (here, since the run's start).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Timestamp {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Timestamp {
    /// The timestamp of a log time in nanoseconds.
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Serialize)]
struct LogMessage<'a> {
    timestamp: Timestamp,
    level: u8,
    message: &'a str,
    name: &'a str,
    file: &'a str,
    line: u32,
}

impl Logger {
    /// Registers a `foxglove.Log` channel (shown by Foxglove's Log panel).
    pub fn add_log_channel(&mut self, topic: &str) -> Result<ChannelId, LogError> {
        self.add_channel(topic, LOG, &log_schema().to_string())
    }

    /// Logs a text message on a `foxglove.Log` channel. `name` is the emitting component.
    pub fn log_text(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        level: LogLevel,
        name: &str,
        message: &str,
    ) -> Result<(), LogError> {
        let msg = LogMessage {
            timestamp: Timestamp::from_ns(log_time_ns),
            level: level as u8,
            message,
            name,
            file: "",
            line: 0,
        };
        self.log(channel, log_time_ns, &msg)
    }
}

/// A set of named frames, each with a parent, whose transforms are logged together as one
/// `foxglove.FrameTransforms` message. Parents that are not themselves frames of the set (e.g.
/// `world`) are roots: the poses given for their children are taken to be in the root frame.
#[derive(Debug, Clone, Default)]
pub struct FrameTree {
    names: Vec<String>,
    parents: Vec<String>,
}

impl FrameTree {
    /// An empty tree.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds frame `name` with parent `parent`; returns its index (the position of its pose in
    /// [`Logger::log_transforms`]). Parents must be added before their children.
    pub fn add(&mut self, name: &str, parent: &str) -> usize {
        self.names.push(name.to_string());
        self.parents.push(parent.to_string());
        self.names.len() - 1
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when the tree has no frames.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Index of frame `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Frame names in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

/// A registered `foxglove.FrameTransforms` channel (see [`Logger::add_transforms`]).
#[derive(Debug, Clone)]
pub struct TransformsChannel {
    id: ChannelId,
    /// `","parent_frame_id":"..","child_frame_id":"..","translation":{"x":` per frame.
    ids: Vec<Box<[u8]>>,
    /// Index of each frame's parent within the tree, or None for a root parent.
    parent_index: Vec<Option<usize>>,
}

impl TransformsChannel {
    /// The underlying channel.
    pub fn id(&self) -> ChannelId {
        self.id
    }

    /// Number of frames in each message.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when the tree is empty (never, for a registered channel).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}

fn write_timestamp(buf: &mut Vec<u8>, ns: u64) {
    let t = Timestamp::from_ns(ns);
    buf.extend_from_slice(b"{\"sec\":");
    write_u64(buf, t.sec);
    buf.extend_from_slice(b",\"nsec\":");
    write_u64(buf, u64::from(t.nsec));
    buf.push(b'}');
}

fn write_xyz(buf: &mut Vec<u8>, x: f64, y: f64, z: f64) {
    buf.extend_from_slice(b"{\"x\":");
    write_f32(buf, x);
    buf.extend_from_slice(b",\"y\":");
    write_f32(buf, y);
    buf.extend_from_slice(b",\"z\":");
    write_f32(buf, z);
    buf.push(b'}');
}

fn write_quaternion(buf: &mut Vec<u8>, iso: &Isometry3<f64>) {
    write_rotation(buf, &iso.rotation);
}

fn write_rotation(buf: &mut Vec<u8>, rotation: &UnitQuaternion<f64>) {
    let q = rotation.quaternion();
    buf.extend_from_slice(b"{\"x\":");
    write_f32(buf, q.i);
    buf.extend_from_slice(b",\"y\":");
    write_f32(buf, q.j);
    buf.extend_from_slice(b",\"z\":");
    write_f32(buf, q.k);
    buf.extend_from_slice(b",\"w\":");
    write_f32(buf, q.w);
    buf.push(b'}');
}

fn write_color(buf: &mut Vec<u8>, c: [f64; 4]) {
    buf.extend_from_slice(b"{\"r\":");
    write_f32(buf, c[0]);
    buf.extend_from_slice(b",\"g\":");
    write_f32(buf, c[1]);
    buf.extend_from_slice(b",\"b\":");
    write_f32(buf, c[2]);
    buf.extend_from_slice(b",\"a\":");
    write_f32(buf, c[3]);
    buf.push(b'}');
}

const IDENTITY_POSE: &[u8] =
    b"{\"position\":{\"x\":0,\"y\":0,\"z\":0},\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}";

impl Logger {
    /// Registers a `foxglove.FrameTransforms` channel for the frames of `tree`.
    pub fn add_transforms(
        &mut self,
        topic: &str,
        tree: &FrameTree,
    ) -> Result<TransformsChannel, LogError> {
        let invalid = |reason: String| LogError::InvalidChannel {
            path: self.path().to_path_buf(),
            topic: topic.to_string(),
            reason,
        };
        if tree.is_empty() {
            return Err(invalid("the frame tree is empty".into()));
        }
        let mut parent_index = Vec::with_capacity(tree.len());
        for (i, (name, parent)) in tree.names.iter().zip(&tree.parents).enumerate() {
            if name.is_empty() || parent.is_empty() {
                return Err(invalid(format!("frame #{i} has an empty name or parent")));
            }
            if name == parent {
                return Err(invalid(format!("frame {name:?} is its own parent")));
            }
            if tree.names[..i].contains(name) {
                return Err(invalid(format!("frame {name:?} appears twice")));
            }
            match tree.index_of(parent) {
                Some(p) if p < i => parent_index.push(Some(p)),
                Some(_) => {
                    return Err(invalid(format!(
                        "frame {name:?}: parent {parent:?} must be added before its child"
                    )))
                }
                None => parent_index.push(None),
            }
        }
        let id = self.add_channel(
            topic,
            FRAME_TRANSFORMS,
            &frame_transforms_schema().to_string(),
        )?;
        let ids = tree
            .names
            .iter()
            .zip(&tree.parents)
            .map(|(n, p)| {
                format!(
                    ",\"parent_frame_id\":{},\"child_frame_id\":{},\"translation\":",
                    json_string(p),
                    json_string(n)
                )
                .into_bytes()
                .into_boxed_slice()
            })
            .collect();
        Ok(TransformsChannel {
            id,
            ids,
            parent_index,
        })
    }

    /// Logs the transforms of every frame of the channel's tree. `poses[i]` is the pose of frame
    /// `i` in the root (world) frame; for frames whose parent is in the tree the logged transform
    /// is the pose relative to that parent, `parent⁻¹ · child`.
    pub fn log_transforms(
        &mut self,
        channel: &TransformsChannel,
        log_time_ns: u64,
        poses: &[Isometry3<f64>],
    ) -> Result<(), LogError> {
        self.check_len(channel.id, "frame poses", channel.ids.len(), poses.len())?;
        self.log_encoded(channel.id, log_time_ns, |buf| {
            buf.extend_from_slice(b"{\"transforms\":[");
            for (i, pose) in poses.iter().enumerate() {
                if i > 0 {
                    buf.push(b',');
                }
                let rel = match channel.parent_index[i] {
                    Some(p) => poses[p].inv_mul(pose),
                    None => *pose,
                };
                buf.extend_from_slice(b"{\"timestamp\":");
                write_timestamp(buf, log_time_ns);
                buf.extend_from_slice(&channel.ids[i]);
                let t = &rel.translation.vector;
                write_xyz(buf, t.x, t.y, t.z);
                buf.extend_from_slice(b",\"rotation\":");
                write_quaternion(buf, &rel);
                buf.push(b'}');
            }
            buf.extend_from_slice(b"]}");
        })
    }
}

/// What a scene channel draws: each "chain" as a line strip through the origins of a list of
/// frames of a [`FrameTree`] (an arm's links), each "box" as a cube attached to a frame
/// (the object), and each "arrow" entity as one arrow given at every update (or none).
#[derive(Debug, Clone, Default)]
pub struct SceneLayout {
    chains: Vec<(String, Vec<usize>, [f64; 4])>,
    boxes: Vec<(String, usize, [f64; 3], [f64; 4])>,
    arrows: Vec<String>,
    /// Line thickness in metres.
    pub line_thickness: f64,
    /// Diameter of an arrow's shaft, metres (its head is [`ARROW_HEAD_SCALE`] times wider).
    pub arrow_diameter: f64,
}

/// An arrow's head: its diameter is this many shaft diameters, and its length the same number
/// of shaft diameters or a quarter of the arrow's length, whichever is shorter.
pub const ARROW_HEAD_SCALE: f64 = 2.5;

/// One arrow of an arrow entity ([`SceneLayout::arrow`]) at an update: from `tail` along
/// `vector` (root frame, metres; the arrow's whole length, head included, is ‖vector‖), in
/// `rgba` (0..1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneArrow {
    /// Where the arrow starts.
    pub tail: [f64; 3],
    /// From the tail to the head's tip.
    pub vector: [f64; 3],
    /// Colour.
    pub rgba: [f64; 4],
}

impl SceneLayout {
    /// An empty scene with 1.5 cm lines and 6 mm arrow shafts.
    pub fn new() -> Self {
        Self {
            line_thickness: 0.015,
            arrow_diameter: 0.006,
            ..Self::default()
        }
    }

    /// Draws entity `id` as one arrow in the root frame, given at each update
    /// ([`Logger::log_scene_with_arrows`]); an update without it clears the entity.
    pub fn arrow(mut self, id: &str) -> Self {
        self.arrows.push(id.to_string());
        self
    }

    /// Draws entity `id` as a line strip through the origins of `frames` (indices into the frame
    /// tree), in `rgba` (0..1).
    pub fn chain(mut self, id: &str, frames: Vec<usize>, rgba: [f64; 4]) -> Self {
        self.chains.push((id.to_string(), frames, rgba));
        self
    }

    /// Draws entity `id` as a box of `size` (metres) centred on frame `frame`, in `rgba`.
    pub fn cube(mut self, id: &str, frame: usize, size: [f64; 3], rgba: [f64; 4]) -> Self {
        self.boxes.push((id.to_string(), frame, size, rgba));
        self
    }
}

/// A registered `foxglove.SceneUpdate` channel (see [`Logger::add_scene`]).
#[derive(Debug, Clone)]
pub struct SceneChannel {
    id: ChannelId,
    layout: SceneLayout,
    frames: usize,
    /// `,"frame_id":..,"id":..,` text per chain, then per box, then per arrow.
    chain_ids: Vec<Box<[u8]>>,
    box_ids: Vec<Box<[u8]>>,
    arrow_ids: Vec<Box<[u8]>>,
}

impl SceneChannel {
    /// The underlying channel.
    pub fn id(&self) -> ChannelId {
        self.id
    }
}

impl Logger {
    /// Registers a `foxglove.SceneUpdate` channel drawing `layout` over the frames of `tree`
    /// (chains are drawn in `root_frame`, the frame the poses are given in, e.g. `world`).
    pub fn add_scene(
        &mut self,
        topic: &str,
        tree: &FrameTree,
        root_frame: &str,
        layout: SceneLayout,
    ) -> Result<SceneChannel, LogError> {
        let n = tree.len();
        let bad = layout
            .chains
            .iter()
            .any(|(_, f, _)| f.iter().any(|&i| i >= n))
            || layout.boxes.iter().any(|(_, f, _, _)| *f >= n);
        if bad || (layout.chains.is_empty() && layout.boxes.is_empty()) {
            return Err(LogError::InvalidChannel {
                path: self.path().to_path_buf(),
                topic: topic.to_string(),
                reason: "the scene is empty or refers to a frame outside the frame tree".into(),
            });
        }
        let schema = match layout.arrows.is_empty() {
            true => scene_update_schema(),
            false => scene_update_schema_with_arrows(),
        };
        let id = self.add_channel(topic, SCENE_UPDATE, &schema.to_string())?;
        let in_root = |name: &String| {
            format!(
                ",\"frame_id\":{},\"id\":{},",
                json_string(root_frame),
                json_string(name)
            )
            .into_bytes()
            .into_boxed_slice()
        };
        let chain_ids = layout
            .chains
            .iter()
            .map(|(name, _, _)| in_root(name))
            .collect();
        let arrow_ids = layout.arrows.iter().map(in_root).collect();
        let box_ids = layout
            .boxes
            .iter()
            .map(|(name, frame, _, _)| {
                format!(
                    ",\"frame_id\":{},\"id\":{},",
                    json_string(&tree.names[*frame]),
                    json_string(name)
                )
                .into_bytes()
                .into_boxed_slice()
            })
            .collect();
        Ok(SceneChannel {
            id,
            layout,
            frames: n,
            chain_ids,
            box_ids,
            arrow_ids,
        })
    }

    /// Logs the scene for the frame poses `poses` (in the root frame, as for
    /// [`Logger::log_transforms`]), of a layout without arrow entities.
    pub fn log_scene(
        &mut self,
        channel: &SceneChannel,
        log_time_ns: u64,
        poses: &[Isometry3<f64>],
    ) -> Result<(), LogError> {
        self.log_scene_with_arrows(channel, log_time_ns, poses, &[])
    }

    /// Logs the scene for the frame poses `poses` and, per arrow entity of the layout (in
    /// [`SceneLayout::arrow`] order), its arrow or `None` (the entity drawn empty, so an arrow
    /// of an earlier update disappears). Errors when `arrows` does not have one entry per arrow
    /// entity.
    pub fn log_scene_with_arrows(
        &mut self,
        channel: &SceneChannel,
        log_time_ns: u64,
        poses: &[Isometry3<f64>],
        arrows: &[Option<SceneArrow>],
    ) -> Result<(), LogError> {
        self.check_len(channel.id, "frame poses", channel.frames, poses.len())?;
        let n_arrows = channel.layout.arrows.len();
        self.check_len(channel.id, "scene arrows", n_arrows, arrows.len())?;
        self.log_encoded(channel.id, log_time_ns, |buf| {
            buf.extend_from_slice(b"{\"deletions\":[],\"entities\":[");
            let mut first = true;
            let entity_start = |buf: &mut Vec<u8>, first: &mut bool| {
                if !*first {
                    buf.push(b',');
                }
                *first = false;
                buf.extend_from_slice(b"{\"timestamp\":");
                write_timestamp(buf, log_time_ns);
            };
            const TAIL_HEAD: &[u8] =
                b"\"lifetime\":{\"sec\":0,\"nsec\":0},\"metadata\":[],\"arrows\":[],\"spheres\":[],\"cylinders\":[],\"triangles\":[],\"texts\":[],\"models\":[],";
            for (k, (_, frames, rgba)) in channel.layout.chains.iter().enumerate() {
                entity_start(buf, &mut first);
                buf.extend_from_slice(&channel.chain_ids[k]);
                buf.extend_from_slice(TAIL_HEAD);
                buf.extend_from_slice(b"\"frame_locked\":false,\"cubes\":[],\"lines\":[{\"type\":0,\"pose\":");
                buf.extend_from_slice(IDENTITY_POSE);
                buf.extend_from_slice(b",\"thickness\":");
                write_f32(buf, channel.layout.line_thickness);
                buf.extend_from_slice(b",\"scale_invariant\":false,\"points\":[");
                for (j, &f) in frames.iter().enumerate() {
                    if j > 0 {
                        buf.push(b',');
                    }
                    let p: Point3<f64> = poses[f].translation.vector.into();
                    write_xyz(buf, p.x, p.y, p.z);
                }
                buf.extend_from_slice(b"],\"color\":");
                write_color(buf, *rgba);
                buf.extend_from_slice(b",\"colors\":[],\"indices\":[]}]}");
            }
            for (k, (_, _, size, rgba)) in channel.layout.boxes.iter().enumerate() {
                entity_start(buf, &mut first);
                buf.extend_from_slice(&channel.box_ids[k]);
                buf.extend_from_slice(TAIL_HEAD);
                buf.extend_from_slice(b"\"frame_locked\":true,\"lines\":[],\"cubes\":[{\"pose\":");
                buf.extend_from_slice(IDENTITY_POSE);
                buf.extend_from_slice(b",\"size\":");
                write_xyz(buf, size[0], size[1], size[2]);
                buf.extend_from_slice(b",\"color\":");
                write_color(buf, *rgba);
                buf.extend_from_slice(b"}]}");
            }
            const ARROW_TAIL: &[u8] =
                b"\"lifetime\":{\"sec\":0,\"nsec\":0},\"metadata\":[],\"spheres\":[],\"cylinders\":[],\"triangles\":[],\"texts\":[],\"models\":[],\"frame_locked\":false,\"cubes\":[],\"lines\":[],\"arrows\":[";
            for (k, arrow) in arrows.iter().enumerate() {
                entity_start(buf, &mut first);
                buf.extend_from_slice(&channel.arrow_ids[k]);
                buf.extend_from_slice(ARROW_TAIL);
                if let Some(a) = arrow {
                    write_arrow(buf, a, channel.layout.arrow_diameter);
                }
                buf.extend_from_slice(b"]}");
            }
            buf.extend_from_slice(b"]}");
        })
    }
}

/// One `foxglove.ArrowPrimitive` of `arrow` with a shaft of diameter `d`: its pose's +x along
/// the arrow's vector; nothing for a vector of zero (or not finite) length.
fn write_arrow(buf: &mut Vec<u8>, arrow: &SceneArrow, d: f64) {
    let v = Vector3::from(arrow.vector);
    let length = v.norm();
    if !(length.is_finite() && length > 0.0) {
        return;
    }
    let rotation = UnitQuaternion::rotation_between(&Vector3::x(), &v).unwrap_or_else(|| {
        // Antiparallel to +x: a half turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    });
    let head = (ARROW_HEAD_SCALE * d).min(0.25 * length);
    buf.extend_from_slice(b"{\"pose\":{\"position\":");
    write_xyz(buf, arrow.tail[0], arrow.tail[1], arrow.tail[2]);
    buf.extend_from_slice(b",\"orientation\":");
    write_rotation(buf, &rotation);
    buf.extend_from_slice(b"},\"shaft_length\":");
    write_f32(buf, length - head);
    buf.extend_from_slice(b",\"shaft_diameter\":");
    write_f32(buf, d);
    buf.extend_from_slice(b",\"head_length\":");
    write_f32(buf, head);
    buf.extend_from_slice(b",\"head_diameter\":");
    write_f32(buf, ARROW_HEAD_SCALE * d);
    buf.extend_from_slice(b",\"color\":");
    write_color(buf, arrow.rgba);
    buf.push(b'}');
}
