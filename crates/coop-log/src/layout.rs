//! A Foxglove layout for one run log, made from the log's own channels and schemas, so that every
//! plotted path names a field the log has (the arms', joints' and axes' own names, whatever the
//! robot). coop-sim writes it as `layout.json` beside `run.mcap` ([`crate::RunLog::foxglove_layout`],
//! from the channels as registered); Foxglove imports it with "Import layout from file".
//! docs/foxglove_layout.json is the same layout for the paper's pair.

use serde_json::{json, Value};

use crate::export::number_fields;
use crate::topics;

const COLORS: [&str; 10] = [
    "#4e79a7", "#f28e2c", "#e15759", "#76b7b2", "#59a14f", "#edc949", "#af7aa1", "#ff9da7",
    "#9c755f", "#bab0ab",
];

/// The Foxglove layout of a log with `channels` (topic, JSON Schema): a 3D panel (`/tf`,
/// `/scene`, a URDF layer per `/arms/<arm>/robot_description` topic), the events, and plot panels of the tracking error, the pose against the reference,
/// the control wrench, σ (FTISMC runs), the observer (runs with one), each arm's joint efforts and
/// the grasp forces. Plot paths are `topic.field.subfield` of fields the schemas declare; a
/// channel the log lacks gives no panel. A log being written gives its channels with
/// [`crate::RunLog::foxglove_layout`]; for a finished file, pair each [`crate::ChannelInfo`]'s
/// topic with its parsed `schema`.
pub fn foxglove_layout<'a>(channels: impl IntoIterator<Item = (&'a str, &'a Value)>) -> Value {
    let channels: Vec<(&str, &Value)> = channels.into_iter().collect();
    let paths = |topic: &str, group: Option<&str>| -> Vec<String> {
        let Some((_, schema)) = channels.iter().find(|(t, _)| *t == topic) else {
            return Vec::new();
        };
        let mut fields = Vec::new();
        number_fields(schema, &mut Vec::new(), &mut fields);
        fields
            .into_iter()
            .filter(|f| group.map_or(true, |g| f.first().is_some_and(|h| h == g)))
            .map(|f| format!("{topic}.{}", f.join(".")))
            .collect()
    };
    let mut plots: Vec<(&str, &str, Vec<String>)> = vec![
        (
            "Plot!error",
            "Tracking error (m, rad)",
            paths(topics::TRACKING_ERROR, Some("pose")),
        ),
        (
            "Plot!pose",
            "Object pose and reference",
            [
                paths(topics::OBJECT_POSE, None),
                paths(topics::REFERENCE, Some("pose")),
            ]
            .concat(),
        ),
        (
            "Plot!wrench",
            "Control wrench u (N, N m)",
            paths(topics::CONTROL_WRENCH, Some("u")),
        ),
        (
            "Plot!sigma",
            "Sliding variable σ",
            paths(topics::SIGMA, None),
        ),
        (
            "Plot!observer",
            "Observer: Θ̂ and the true Θ",
            [
                paths(topics::OBSERVER, Some("estimate")),
                paths(topics::OBSERVER, Some("true")),
            ]
            .concat(),
        ),
        (
            "Plot!torques",
            "Joint efforts (N m, N)",
            channels
                .iter()
                .filter(|(t, _)| t.starts_with("/arms/") && t.ends_with("/joint_state"))
                .flat_map(|(t, _)| paths(t, Some("effort")))
                .collect(),
        ),
        (
            "Plot!forces",
            "Grasp and internal forces (N, N m)",
            [
                paths(topics::GRASP_FORCES, None),
                paths(topics::INTERNAL_FORCES, None),
            ]
            .concat(),
        ),
    ];
    plots.retain(|(_, _, p)| !p.is_empty());
    let mut config = serde_json::Map::new();
    config.insert("3D!arms".into(), three_d(&urdf_layers(&channels)));
    config.insert(
        "RosOut!events".into(),
        json!({"searchTerms": [], "minLogLevel": 1, "topicToRender": topics::EVENTS}),
    );
    for (id, title, p) in &plots {
        config.insert(id.to_string(), plot(title, p));
    }
    let ids: Vec<Value> = plots.iter().map(|(id, _, _)| json!(id)).collect();
    json!({
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": {"direction": "column", "first": "3D!arms", "second": "RosOut!events", "splitPercentage": 75},
            "second": split(&ids, "column"),
            "splitPercentage": 34
        }
    })
}

/// The panels `ids` as a balanced tree of splits.
fn split(ids: &[Value], direction: &str) -> Value {
    match ids {
        [] => Value::Null,
        [one] => one.clone(),
        _ => {
            let (a, b) = ids.split_at(ids.len() / 2);
            let other = if direction == "row" { "column" } else { "row" };
            json!({
                "direction": direction,
                "first": split(a, other),
                "second": split(b, other),
                "splitPercentage": 100.0 * a.len() as f64 / ids.len() as f64
            })
        }
    }
}

fn plot(title: &str, paths: &[String]) -> Value {
    let paths: Vec<Value> = paths
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let label = p.split_once('.').map_or(p.as_str(), |(_, f)| f);
            json!({
                "value": p,
                "enabled": true,
                "timestampMethod": "receiveTime",
                "label": label,
                "color": COLORS[k % COLORS.len()]
            })
        })
        .collect();
    json!({
        "title": title,
        "paths": paths,
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": false,
        "isSynced": true,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240
    })
}

/// One Foxglove URDF layer (`foxglove.Urdf`, source "topic") per robot-description channel, in
/// the colour of the arm's line strip (the arm's place among the joint-state channels).
fn urdf_layers(channels: &[(&str, &Value)]) -> Vec<(String, Value)> {
    let arms: Vec<&str> = channels
        .iter()
        .filter_map(|(t, _)| t.strip_prefix("/arms/")?.strip_suffix("/joint_state"))
        .collect();
    channels
        .iter()
        .filter_map(|(t, _)| t.strip_prefix("/arms/")?.strip_suffix("/robot_description"))
        .enumerate()
        .map(|(i, arm)| {
            let k = arms.iter().position(|a| *a == arm).unwrap_or(i);
            let id = format!("urdf-{arm}");
            let layer = json!({
                "layerId": "foxglove.Urdf", "instanceId": id, "label": format!("{arm} (URDF)"),
                "visible": true, "frameLocked": true, "sourceType": "topic",
                "topic": topics::robot_description(arm), "url": "", "filePath": "", "parameter": "",
                "framePrefix": "", "displayMode": "auto",
                "fallbackColor": arm_color_hex(k), "order": 2 + i
            });
            (id, layer)
        })
        .collect()
}

fn three_d(urdf_layers: &[(String, Value)]) -> Value {
    let mut layers = serde_json::Map::new();
    layers.insert(
        "grid".into(),
        json!({
            "layerId": "foxglove.Grid", "instanceId": "grid", "label": "Grid (x-y plane, 0.1 m)",
            "visible": true, "frameLocked": true, "size": 2, "divisions": 20, "lineWidth": 1,
            "color": "#248eff", "position": [0, 0, 0], "rotation": [0, 0, 0], "order": 1
        }),
    );
    for (id, layer) in urdf_layers {
        layers.insert(id.clone(), layer.clone());
    }
    json!({
        "followTf": "world",
        "followMode": "follow-none",
        "scene": {"transforms": {"showLabel": true, "axisScale": 0.5, "labelSize": 0.04}},
        "cameraState": {
            "perspective": true, "distance": 2.5, "phi": 45, "thetaOffset": 45,
            "target": [0, 0, 0], "targetOffset": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
            "fovy": 45, "near": 0.01, "far": 100
        },
        "topics": {topics::TF: {"visible": true}, topics::SCENE: {"visible": true}},
        "layers": layers
    })
}

/// The colours of the arms' line strips on `/scene`, arm k the k-th (mod 4), RGBA.
pub(crate) const ARM_COLORS: [[f64; 4]; 4] = [
    [0.20, 0.55, 0.95, 1.0],
    [0.95, 0.45, 0.15, 1.0],
    [0.25, 0.75, 0.35, 1.0],
    [0.75, 0.30, 0.80, 1.0],
];

/// The colour of arm `k`'s line strip, `#rrggbb` (for the layout's URDF layers).
fn arm_color_hex(k: usize) -> String {
    let c = ARM_COLORS[k % ARM_COLORS.len()];
    let byte = |v: f64| (v * 255.0).round() as u8;
    format!("#{:02x}{:02x}{:02x}", byte(c[0]), byte(c[1]), byte(c[2]))
}
