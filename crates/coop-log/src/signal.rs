//! Numeric "signal" channels: a fixed layout of named number fields, optionally in named groups,
//! written as a plain JSON object that Foxglove's Plot panel reads by name
//! (`/control/wrench.u.fx`), without allocating per message.

use serde_json::{json, Map, Value};

use crate::writer::{ChannelId, Logger, Precision};
use crate::LogError;

/// One group of fields. A group without a name puts its fields at the top level of the message.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Group {
    name: Option<String>,
    fields: Vec<String>,
}

/// The layout of a signal message: an ordered list of named fields, optionally grouped, e.g.
/// `{"u": {"fx": .., "fy": .., "tz": ..}, "u0": {...}}`. Values are given to
/// [`Logger::log_signal`] as one flat slice in layout order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SignalLayout {
    groups: Vec<Group>,
}

impl SignalLayout {
    /// An empty layout (add fields with [`SignalLayout::fields`] / [`SignalLayout::group`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// A layout of top-level fields: `{"x": .., "y": .., "theta": ..}`.
    pub fn flat<S: AsRef<str>>(fields: &[S]) -> Self {
        Self::new().fields(fields)
    }

    /// Appends top-level fields.
    pub fn fields<S: AsRef<str>>(mut self, fields: &[S]) -> Self {
        self.groups.push(Group {
            name: None,
            fields: fields.iter().map(|s| s.as_ref().to_string()).collect(),
        });
        self
    }

    /// Appends a named group of fields: `"name": {"a": .., "b": ..}`.
    pub fn group<S: AsRef<str>>(mut self, name: &str, fields: &[S]) -> Self {
        self.groups.push(Group {
            name: Some(name.to_string()),
            fields: fields.iter().map(|s| s.as_ref().to_string()).collect(),
        });
        self
    }

    /// Number of values a message holds.
    pub fn len(&self) -> usize {
        self.groups.iter().map(|g| g.fields.len()).sum()
    }

    /// True when the layout has no fields.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks that names are non-empty and unique where they share an object; returns the reason
    /// otherwise.
    fn validate(&self) -> Result<(), String> {
        if self.is_empty() {
            return Err("the layout has no fields".into());
        }
        let mut top: Vec<&str> = Vec::new();
        for g in &self.groups {
            match &g.name {
                Some(n) => {
                    if n.is_empty() {
                        return Err("empty group name".into());
                    }
                    if g.fields.is_empty() {
                        return Err(format!("group {n:?} has no fields"));
                    }
                    top.push(n);
                    let mut inner: Vec<&str> = Vec::new();
                    for f in &g.fields {
                        if f.is_empty() {
                            return Err(format!("empty field name in group {n:?}"));
                        }
                        if inner.contains(&f.as_str()) {
                            return Err(format!("field {f:?} appears twice in group {n:?}"));
                        }
                        inner.push(f);
                    }
                }
                None => {
                    for f in &g.fields {
                        if f.is_empty() {
                            return Err("empty field name".into());
                        }
                        top.push(f);
                    }
                }
            }
        }
        let mut sorted = top.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("name {:?} appears twice at the top level", w[0]));
        }
        Ok(())
    }

    /// The JSON Schema of messages with this layout.
    pub fn json_schema(&self, title: &str, description: &str) -> Value {
        let number = |name: &str| json!({"type": "number", "description": name});
        let mut props = Map::new();
        let mut required = Vec::new();
        for g in &self.groups {
            match &g.name {
                Some(n) => {
                    let mut inner = Map::new();
                    for f in &g.fields {
                        inner.insert(f.clone(), number(&format!("{n}.{f}")));
                    }
                    props.insert(
                        n.clone(),
                        json!({"type": "object", "properties": inner, "required": g.fields}),
                    );
                    required.push(Value::String(n.clone()));
                }
                None => {
                    for f in &g.fields {
                        props.insert(f.clone(), number(f));
                        required.push(Value::String(f.clone()));
                    }
                }
            }
        }
        json!({
            "title": title,
            "description": description,
            "type": "object",
            "properties": props,
            "required": required,
        })
    }

    /// The JSON text that precedes each value, and the text after the last one.
    fn fragments(&self) -> (Vec<Box<[u8]>>, Box<[u8]>) {
        let mut frags = Vec::with_capacity(self.len());
        let mut pending = String::from("{");
        let mut first_top = true;
        for g in &self.groups {
            match &g.name {
                Some(n) => {
                    if !first_top {
                        pending.push(',');
                    }
                    first_top = false;
                    pending.push_str(&json_string(n));
                    pending.push_str(":{");
                    for (k, f) in g.fields.iter().enumerate() {
                        if k > 0 {
                            pending.push(',');
                        }
                        pending.push_str(&json_string(f));
                        pending.push(':');
                        frags.push(std::mem::take(&mut pending).into_bytes().into_boxed_slice());
                    }
                    pending.push('}');
                }
                None => {
                    for f in &g.fields {
                        if !first_top {
                            pending.push(',');
                        }
                        first_top = false;
                        pending.push_str(&json_string(f));
                        pending.push(':');
                        frags.push(std::mem::take(&mut pending).into_bytes().into_boxed_slice());
                    }
                }
            }
        }
        pending.push('}');
        (frags, pending.into_bytes().into_boxed_slice())
    }
}

/// A registered signal channel (see [`Logger::add_signal`]).
#[derive(Debug, Clone)]
pub struct SignalChannel {
    id: ChannelId,
    fragments: Vec<Box<[u8]>>,
    close: Box<[u8]>,
    precision: Precision,
}

impl SignalChannel {
    /// The underlying channel.
    pub fn id(&self) -> ChannelId {
        self.id
    }

    /// Number of values each message holds.
    pub fn len(&self) -> usize {
        self.fragments.len()
    }

    /// True when the layout has no values (never, for a registered channel).
    pub fn is_empty(&self) -> bool {
        self.fragments.is_empty()
    }
}

/// A JSON string literal for `s` (quotes and escapes included).
pub(crate) fn json_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".to_string())
}

/// Appends `v` as a JSON number: the shortest text that reads back as the same f64;
/// NaN and infinities (which JSON cannot hold) as `null`.
#[inline]
pub(crate) fn write_f64(buf: &mut Vec<u8>, v: f64) {
    // serde_json formats finite floats with ryu and writes non-finite ones as null; writing
    // into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *buf, &v);
}

/// Appends `v` rounded to f32 as a JSON number: the shortest text that reads back as the same
/// f32 (at most 9 significant digits); NaN and infinities as `null`.
#[inline]
pub(crate) fn write_f32(buf: &mut Vec<u8>, v: f64) {
    let _ = serde_json::to_writer(&mut *buf, &(v as f32));
}

/// Appends `v` as a JSON integer.
#[inline]
pub(crate) fn write_u64(buf: &mut Vec<u8>, v: u64) {
    let _ = serde_json::to_writer(&mut *buf, &v);
}

impl Logger {
    /// Registers a signal channel: `topic`, schema `schema_name` (e.g. `coop.ControlWrench`),
    /// generated from `layout` with `description` (say the units and frames there).
    pub fn add_signal(
        &mut self,
        topic: &str,
        schema_name: &str,
        description: &str,
        layout: &SignalLayout,
    ) -> Result<SignalChannel, LogError> {
        self.add_signal_with_metadata(
            topic,
            schema_name,
            description,
            layout,
            &std::collections::BTreeMap::new(),
        )
    }

    /// Like [`Logger::add_signal`], with channel metadata.
    pub fn add_signal_with_metadata(
        &mut self,
        topic: &str,
        schema_name: &str,
        description: &str,
        layout: &SignalLayout,
        metadata: &std::collections::BTreeMap<String, String>,
    ) -> Result<SignalChannel, LogError> {
        layout
            .validate()
            .map_err(|reason| LogError::InvalidChannel {
                path: self.path().to_path_buf(),
                topic: topic.to_string(),
                reason,
            })?;
        let schema = layout.json_schema(schema_name, description).to_string();
        let id = self.add_channel_with_metadata(topic, schema_name, &schema, metadata)?;
        let (fragments, close) = layout.fragments();
        Ok(SignalChannel {
            id,
            fragments,
            close,
            precision: self.precision(),
        })
    }

    /// Logs one signal message: `values` in layout order.
    pub fn log_signal(
        &mut self,
        channel: &SignalChannel,
        log_time_ns: u64,
        values: &[f64],
    ) -> Result<(), LogError> {
        self.log_signal_parts(channel, log_time_ns, &[values])
    }

    /// Logs one signal message whose values, in layout order, are the concatenation of `parts`
    /// (e.g. `&[&u, &u0, &us, &ud]`), without copying them together first.
    pub fn log_signal_parts(
        &mut self,
        channel: &SignalChannel,
        log_time_ns: u64,
        parts: &[&[f64]],
    ) -> Result<(), LogError> {
        let got: usize = parts.iter().map(|p| p.len()).sum();
        self.check_len(
            channel.id,
            "the channel layout's fields",
            channel.fragments.len(),
            got,
        )?;
        let write = match channel.precision {
            Precision::F64 => write_f64,
            Precision::F32 => write_f32,
        };
        self.log_encoded(channel.id, log_time_ns, |buf| {
            let mut frags = channel.fragments.iter();
            for part in parts {
                for &v in part.iter() {
                    if let Some(f) = frags.next() {
                        buf.extend_from_slice(f);
                    }
                    write(buf, v);
                }
            }
            buf.extend_from_slice(&channel.close);
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encode(layout: &SignalLayout, values: &[f64]) -> String {
        let (frags, close) = layout.fragments();
        let mut buf = Vec::new();
        for (f, &v) in frags.iter().zip(values) {
            buf.extend_from_slice(f);
            write_f64(&mut buf, v);
        }
        buf.extend_from_slice(&close);
        String::from_utf8(buf).unwrap()
    }

    #[test]
    fn flat_layout_writes_named_fields() {
        let l = SignalLayout::flat(&["x", "y", "theta"]);
        let text = encode(&l, &[1.0, -2.5, 0.125]);
        assert_eq!(text, r#"{"x":1.0,"y":-2.5,"theta":0.125}"#);
    }

    #[test]
    fn grouped_layout_nests_and_escapes() {
        let l = SignalLayout::new()
            .fields(&["t"])
            .group("u", &["fx", "fy"])
            .group("we\"ird", &["a\\b"]);
        let text = encode(&l, &[0.5, 1.0, 2.0, f64::NAN]);
        assert_eq!(
            text,
            r#"{"t":0.5,"u":{"fx":1.0,"fy":2.0},"we\"ird":{"a\\b":null}}"#
        );
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["u"]["fy"], 2.0);
    }

    #[test]
    fn duplicate_and_empty_names_are_rejected() {
        assert!(SignalLayout::flat(&["x", "x"]).validate().is_err());
        assert!(SignalLayout::flat::<&str>(&[]).validate().is_err());
        assert!(SignalLayout::new()
            .fields(&["u"])
            .group("u", &["fx"])
            .validate()
            .is_err());
        assert!(SignalLayout::new()
            .group("g", &["a", "a"])
            .validate()
            .is_err());
        assert!(SignalLayout::new().group("", &["a"]).validate().is_err());
        assert!(SignalLayout::new().group("a", &["a"]).validate().is_ok());
    }

    #[test]
    fn schema_lists_every_field() {
        let l = SignalLayout::new().group("position", &["joint1", "joint2"]);
        let s = l.json_schema("coop.JointState", "d");
        assert_eq!(s["title"], "coop.JointState");
        assert_eq!(
            s["properties"]["position"]["properties"]["joint2"]["type"],
            "number"
        );
    }

    proptest::proptest! {
        #[test]
        fn signal_text_round_trips(values in proptest::collection::vec(-1e12f64..1e12, 1..12)) {
            let names: Vec<String> = (0..values.len()).map(|i| format!("v{i}")).collect();
            let l = SignalLayout::new().group("g", &names);
            let v: Value = serde_json::from_str(&encode(&l, &values)).unwrap();
            for (i, x) in values.iter().enumerate() {
                proptest::prop_assert_eq!(v["g"][&names[i]].as_f64().unwrap(), *x);
            }
        }
    }
}
