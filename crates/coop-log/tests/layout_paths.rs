//! docs/foxglove_layout.json plots paths that exist: every Plot series names a topic and a field
//! of a run log written for the paper's two-arm case (arms `left` and `right`), and the 3D and
//! Log panels (and the 3D panel's URDF layers) name topics of that log.

use std::path::Path;

use coop_log::{planar_isometry, read, LogLevel, RunLog};

use crate::common;

#[test]
fn layout_paths_resolve_in_a_run_log() {
    // The arms publish descriptions (as coop-sim's do), which the 3D panel's URDF layers read.
    let mut layout = common::two_arm_layout();
    for arm in &mut layout.arms {
        arm.description = Some(format!("<robot name=\"{}\"/>", arm.name));
    }
    let file = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-log-layout.mcap");
    {
        let mut log = RunLog::create(&file, &layout).unwrap();
        let v = [0.1, 0.2, 0.3];
        log.object_pose(0, &v).unwrap();
        log.object_velocity(0, &v).unwrap();
        log.reference(0, &v, &v, &v).unwrap();
        log.tracking_error(0, &v, &v).unwrap();
        log.control(0, &v, &v, &v, &v).unwrap();
        log.sigma(0, &v).unwrap();
        log.observer(0, &v, &v).unwrap();
        log.joint_state(0, 0, &v[..2], &v[..2], &v[..2]).unwrap();
        log.joint_state(0, 1, &v[..2], &v[..2], &v[..2]).unwrap();
        log.grasp_forces(0, &[1.0; 4]).unwrap();
        log.internal_forces(0, &[1.0; 4]).unwrap();
        log.frames(0, &vec![planar_isometry(0.0, 0.0, 0.0); 9])
            .unwrap();
        log.event(0, LogLevel::Info, "start").unwrap();
    }
    let log = read(&file).unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/foxglove_layout.json"),
    )
    .unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let panels = doc["configById"].as_object().unwrap();
    let mut series = 0;
    let mut logs = 0;
    let mut urdfs = 0;
    for (id, cfg) in panels {
        if id.starts_with("Plot!") {
            for p in cfg["paths"].as_array().unwrap() {
                let path = p["value"].as_str().unwrap();
                let (topic, fields) = path.split_once('.').unwrap();
                let msgs = log
                    .messages(topic)
                    .unwrap_or_else(|e| panic!("{id}: {path}: {e}"));
                let mut v = &msgs[0].value;
                for f in fields.split('.') {
                    v = &v[f];
                }
                assert!(v.is_number(), "{id}: {path} is not a number field");
                series += 1;
            }
        } else if id.starts_with("3D!") {
            for topic in cfg["topics"].as_object().unwrap().keys() {
                assert!(log.channel(topic).is_some(), "{id}: no topic {topic}");
            }
            for (name, layer) in cfg["layers"].as_object().unwrap() {
                if layer["layerId"] == "foxglove.Urdf" {
                    urdfs += 1;
                    let topic = layer["topic"].as_str().unwrap();
                    let ch = log
                        .channel(topic)
                        .unwrap_or_else(|| panic!("{id}: layer {name}: no topic {topic}"));
                    assert_eq!(ch.schema_name, "std_msgs/msg/String");
                }
            }
        } else if id.starts_with("RosOut!") {
            // Foxglove's Log panel keeps its legacy panel type name, RosOut.
            logs += 1;
            let topic = cfg["topicToRender"].as_str().unwrap();
            assert_eq!(log.channel(topic).unwrap().schema_name, "foxglove.Log");
        }
    }
    assert!(series >= 20, "{series} series");
    assert_eq!(logs, 1, "one Log panel");
    assert_eq!(urdfs, 2, "one URDF layer per arm");
    let _ = std::fs::remove_file(&file);
}
