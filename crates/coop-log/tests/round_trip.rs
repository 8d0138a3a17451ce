//! Write a log, read it back: counts, message contents, attachments, metadata; logs left
//! unfinished by an error return or a panic; bad inputs.

use std::collections::BTreeMap;
use std::path::PathBuf;

use coop_log::{
    planar_isometry, read, time_ns, topics, ArmSpec, Compression, LogError, LogLevel, Logger,
    LoggerOptions, ObjectSpace, RunLayout, RunLog, SignalLayout,
};
use serde::{Deserialize, Serialize};

use crate::common;

fn tmp(name: &str) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-log-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn approx(v: &serde_json::Value, expected: f64) {
    let x = v.as_f64().unwrap_or(f64::NAN);
    assert!((x - expected).abs() < 1e-12, "{v} != {expected}");
}

#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Sample {
    step: u32,
    value: f64,
    label: String,
}

#[test]
fn logger_round_trip_with_every_record_kind() {
    let path = tmp("round_trip.mcap");
    let mut log = Logger::create(&path).unwrap();
    let a = log
        .add_channel(
            "/sample",
            "coop.Sample",
            r#"{"type":"object","properties":{"step":{"type":"integer"}}}"#,
        )
        .unwrap();
    let b = log
        .add_signal(
            "/vec",
            "coop.Vec",
            "test vector",
            &SignalLayout::flat(&["x", "y"]),
        )
        .unwrap();
    for k in 0..500u32 {
        let t = u64::from(k) * 1_000_000;
        log.log(
            a,
            t,
            &Sample {
                step: k,
                value: f64::from(k) * 0.5,
                label: format!("s{k}"),
            },
        )
        .unwrap();
        if k % 2 == 0 {
            log.log_signal(&b, t, &[f64::from(k), -f64::from(k)])
                .unwrap();
        }
    }
    log.log_bytes(a, 500_000_000, br#"{"step":500,"value":1.0,"label":"raw"}"#)
        .unwrap();
    log.attach("robot.urdf", "application/xml", b"<robot name=\"r\"/>")
        .unwrap();
    log.add_metadata(
        "run",
        &BTreeMap::from([("controller".to_string(), "ftismc".to_string())]),
    )
    .unwrap();
    log.add_metadata_json(
        "summary",
        &serde_json::json!({"ok": true, "rms": [0.1, 0.2], "name": "x"}),
    )
    .unwrap();
    let stats = log.finish().unwrap();
    assert_eq!(stats.messages, 501 + 250);
    assert_eq!(stats.messages_per_topic["/sample"], 501);
    assert_eq!(stats.messages_per_topic["/vec"], 250);
    assert_eq!(stats.attachments, 1);
    assert_eq!(stats.metadata, 2);
    assert!(stats.chunks >= 1);
    // Finishing twice returns the same figures; logging afterwards is an error, not a panic.
    assert_eq!(log.finish().unwrap(), stats);
    assert!(matches!(
        log.log_signal(&b, 0, &[1.0, 2.0]),
        Err(LogError::Finished { .. })
    ));
    drop(log);

    let file = read(&path).unwrap();
    assert!(file.is_complete());
    let counts = file.message_counts();
    assert_eq!(counts["/sample"], 501);
    assert_eq!(counts["/vec"], 250);
    let ch = file.channel("/vec").unwrap();
    assert_eq!(ch.schema_name, "coop.Vec");
    assert_eq!(ch.schema_encoding, "jsonschema");
    assert_eq!(ch.message_encoding, "json");

    let samples = file.messages_as::<Sample>("/sample").unwrap();
    assert_eq!(samples.len(), 501);
    assert_eq!(samples[7].0, 7_000_000);
    assert_eq!(
        samples[7].1,
        Sample {
            step: 7,
            value: 3.5,
            label: "s7".into()
        }
    );
    assert_eq!(samples[500].1.label, "raw");
    let v = file.messages("/vec").unwrap();
    assert_eq!(v[3].log_time, 6_000_000);
    assert_eq!(v[3].value, serde_json::json!({"x": 6.0, "y": -6.0}));
    assert_eq!(file.time_range(), Some((0, 500_000_000)));

    let att = file.attachment("robot.urdf").unwrap();
    assert_eq!(att.media_type, "application/xml");
    assert_eq!(att.data, b"<robot name=\"r\"/>");
    assert_eq!(
        file.metadata_named("run").unwrap().values["controller"],
        "ftismc"
    );
    let summary = &file.metadata_named("summary").unwrap().values;
    assert_eq!(summary["ok"], "true");
    assert_eq!(summary["rms"], "[0.1,0.2]");
    assert_eq!(summary["name"], "x");
    assert!(matches!(
        file.messages("/nope"),
        Err(LogError::UnknownTopic { .. })
    ));
}

#[test]
fn every_compression_reads_back() {
    for (i, compression) in [Compression::Zstd, Compression::Lz4, Compression::None]
        .into_iter()
        .enumerate()
    {
        let path = tmp(&format!("compression_{i}.mcap"));
        let opts = LoggerOptions {
            compression,
            compression_threads: 0,
            chunk_size: 4096,
            ..LoggerOptions::default()
        };
        let mut log = Logger::create_with(&path, &opts).unwrap();
        let ch = log
            .add_signal("/v", "coop.V", "", &SignalLayout::flat(&["a"]))
            .unwrap();
        for k in 0..2000 {
            log.log_signal(&ch, k, &[k as f64]).unwrap();
        }
        let stats = log.finish().unwrap();
        assert!(stats.chunks > 1, "{compression:?}: small chunks expected");
        let file = read(&path).unwrap();
        let msgs = file.messages("/v").unwrap();
        assert_eq!(msgs.len(), 2000, "{compression:?}");
        assert_eq!(msgs[1234].value["a"], 1234.0);
    }
}

/// Logs `steps` steps of every run channel; the poses are those of a planar two-link pair.
fn log_steps(log: &mut RunLog, steps: u64) -> Result<(), LogError> {
    for k in 0..steps {
        let t = k * 1_000_000;
        let s = k as f64 * 1e-3;
        let d3 = [s, -s, 0.5 * s];
        log.object_pose(t, &d3)?;
        log.object_velocity(t, &d3)?;
        log.reference(t, &d3, &d3, &d3)?;
        log.tracking_error(t, &d3, &d3)?;
        log.control(t, &d3, &d3, &d3, &d3)?;
        log.sigma(t, &d3)?;
        log.observer(t, &d3, &[0.0; 3])?;
        for arm in 0..2 {
            log.joint_state(t, arm, &[s, -s], &[1.0, 2.0], &[3.0, 4.0])?;
        }
        log.grasp_forces(t, &[1.0, 2.0, 3.0, 4.0])?;
        log.internal_forces(t, &[0.5, 0.0, -0.5, 0.0])?;
        let mut poses = vec![planar_isometry(0.3, 0.2, s)];
        for base_x in [0.0, 0.6] {
            let base = planar_isometry(base_x, 0.0, 0.0);
            let l1 = base * planar_isometry(0.0, 0.0, s);
            let l2 = l1 * planar_isometry(0.3, 0.0, -s);
            let tool = l2 * planar_isometry(0.3, 0.0, 0.0);
            poses.extend([base, l1, l2, tool]);
        }
        log.frames(t, &poses)?;
        if k % 100 == 0 {
            log.event(t, LogLevel::Info, &format!("step {k}"))?;
        }
    }
    Ok(())
}

#[test]
fn run_log_channels_and_foxglove_messages() {
    let path = tmp("run.mcap");
    let mut log = RunLog::create(&path, &common::two_arm_layout()).unwrap();
    assert_eq!(log.frame_names()[0], "object");
    assert_eq!(log.frame_names()[2], "left/link1");
    log_steps(&mut log, 250).unwrap();
    log.summary(&serde_json::json!({"ok": true, "controller": "ftismc"}))
        .unwrap();
    log.finish().unwrap();
    drop(log);

    let file = read(&path).unwrap();
    let counts = file.message_counts();
    for topic in [
        topics::OBJECT_POSE,
        topics::OBJECT_VELOCITY,
        topics::REFERENCE,
        topics::TRACKING_ERROR,
        topics::CONTROL_WRENCH,
        topics::SIGMA,
        topics::OBSERVER,
        topics::GRASP_FORCES,
        topics::INTERNAL_FORCES,
        topics::TF,
        topics::SCENE,
        "/arms/left/joint_state",
        "/arms/right/joint_state",
    ] {
        assert_eq!(counts[topic], 250, "{topic}");
    }
    assert_eq!(counts[topics::EVENTS], 3);
    assert_eq!(
        file.channel(topics::TF).unwrap().schema_name,
        "foxglove.FrameTransforms"
    );
    assert_eq!(
        file.channel(topics::EVENTS).unwrap().schema_name,
        "foxglove.Log"
    );
    assert_eq!(
        file.channel(topics::SCENE).unwrap().schema_name,
        "foxglove.SceneUpdate"
    );

    // Transforms: link frames relative to their parent link, timestamps {sec, nsec}.
    let tf = file.messages(topics::TF).unwrap();
    let m = &tf[200].value["transforms"];
    assert_eq!(m.as_array().unwrap().len(), 9);
    assert_eq!(m[0]["child_frame_id"], "object");
    assert_eq!(m[0]["parent_frame_id"], "world");
    assert_eq!(
        m[0]["timestamp"],
        serde_json::json!({"sec": 0, "nsec": 200_000_000})
    );
    assert_eq!(m[3]["child_frame_id"], "left/link2");
    assert_eq!(m[3]["parent_frame_id"], "left/link1");
    // Transforms are written at f32 precision (the f32 nearest each value).
    let f32_eq = |v: &serde_json::Value, x: f64| {
        assert_eq!(v.as_f64().unwrap() as f32, x as f32, "{v} vs {x}");
    };
    let tr = &m[3]["translation"];
    f32_eq(&tr["x"], 0.3);
    assert!(tr["y"].as_f64().unwrap().abs() < 1e-7);
    // link2 is rotated by -0.2 rad about z relative to link1.
    let q = &m[3]["rotation"];
    f32_eq(&q["z"], (-0.1f64).sin());
    f32_eq(&q["w"], (-0.1f64).cos());
    // The right arm's base is at x = 0.6 in the world.
    f32_eq(&m[5]["translation"]["x"], 0.6);

    let scene = file.messages(topics::SCENE).unwrap();
    let entities = &scene[10].value["entities"];
    assert_eq!(entities[0]["id"], "left");
    assert_eq!(
        entities[0]["lines"][0]["points"].as_array().unwrap().len(),
        4
    );
    assert_eq!(entities[2]["frame_id"], "object");
    assert_eq!(entities[2]["cubes"][0]["size"]["x"], 0.3);

    let control = file.messages(topics::CONTROL_WRENCH).unwrap();
    approx(&control[100].value["ud"]["tz"], 0.05);
    let obs = file.messages(topics::OBSERVER).unwrap();
    approx(&obs[100].value["error"]["x"], 0.1);
    let js = file.messages("/arms/right/joint_state").unwrap();
    assert_eq!(js[5].value["effort"]["joint2"], 4.0);
    let many = file.messages_of(&[topics::SIGMA, topics::EVENTS]).unwrap();
    assert_eq!(many[topics::SIGMA], file.messages(topics::SIGMA).unwrap());
    assert_eq!(many[topics::EVENTS].len(), 3);
    assert!(file.messages_of(&["/missing"]).is_err());
    let ev = file.messages(topics::EVENTS).unwrap();
    assert_eq!(ev[1].value["message"], "step 100");
    assert_eq!(ev[1].value["level"], 2);
    let meta = &file.channel("/arms/left/joint_state").unwrap().metadata;
    assert_eq!(meta["joints"], "joint1,joint2");
    assert_eq!(
        file.metadata_named("summary").unwrap().values["controller"],
        "ftismc"
    );
    assert!(file.attachment("summary.json").is_some());
}

#[test]
fn run_dropped_by_an_error_return_is_readable() {
    let path = tmp("error_return.mcap");
    fn run(path: &std::path::Path) -> Result<(), LogError> {
        let mut log = RunLog::create(path, &common::two_arm_layout())?;
        log_steps(&mut log, 120)?;
        // A wrong-length input part-way: an error, and the `?` drops the log unfinished.
        log.sigma(121_000_000, &[1.0, 2.0])?;
        log_steps(&mut log, 1000)
    }
    let err = run(&path).unwrap_err();
    assert!(
        matches!(
            err,
            LogError::Input {
                source: coop_linalg::InputError::WrongLength {
                    expected: 3,
                    got: 2,
                    ..
                },
                ..
            }
        ),
        "{err}"
    );
    let file = read(&path).unwrap();
    assert!(file.is_complete(), "Drop must write the summary");
    assert_eq!(file.message_counts()[topics::SIGMA], 120);
    assert_eq!(file.messages(topics::TF).unwrap().len(), 120);
}

#[test]
fn run_dropped_by_a_panic_is_readable() {
    let path = tmp("panic.mcap");
    let p = path.clone();
    let result = std::panic::catch_unwind(move || {
        let mut log = RunLog::create(&p, &common::two_arm_layout()).unwrap();
        log_steps(&mut log, 300).unwrap();
        panic!("simulated divergence");
    });
    assert!(result.is_err());
    let file = read(&path).unwrap();
    assert!(file.is_complete());
    assert_eq!(file.message_counts()[topics::OBJECT_POSE], 300);
    let poses = file.messages(topics::OBJECT_POSE).unwrap();
    approx(&poses[299].value["x"], 0.299);
}

#[test]
fn panic_inside_an_encoder_leaves_no_partial_message() {
    let path = tmp("encoder_panic.mcap");
    let p = path.clone();
    let result = std::panic::catch_unwind(move || {
        let mut log = Logger::create(&p).unwrap();
        let ch = log.add_channel("/x", "coop.X", "{}").unwrap();
        for k in 0..10 {
            log.log_bytes(ch, k, br#"{"k":1}"#).unwrap();
        }
        let _ = log.log_encoded(ch, 10, |buf| {
            buf.extend_from_slice(b"{\"half");
            panic!("encoder failed");
        });
    });
    assert!(result.is_err());
    let file = read(&path).unwrap();
    assert!(file.is_complete());
    let msgs = file.messages("/x").unwrap();
    assert_eq!(msgs.len(), 10);
}

#[test]
fn file_cut_short_is_read_up_to_its_last_complete_chunk() {
    // A killed process leaves no summary: the reader scans linearly.
    let path = tmp("cut_source.mcap");
    let opts = LoggerOptions {
        chunk_size: 16 * 1024,
        compression_threads: 0,
        ..LoggerOptions::default()
    };
    let mut log = RunLog::create_with(&path, &common::two_arm_layout(), &opts).unwrap();
    log_steps(&mut log, 400).unwrap();
    log.finish().unwrap();
    drop(log);
    let full = std::fs::read(&path).unwrap();
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &full[..full.len() * 2 / 3]).unwrap();
    let file = read(&cut).unwrap();
    assert!(!file.is_complete());
    assert!(file.is_truncated());
    let n = file.message_counts()[topics::OBJECT_POSE];
    assert!(n > 50 && n < 400, "{n}");
    let poses = file.messages(topics::OBJECT_POSE).unwrap();
    assert_eq!(poses.len() as u64, n);
    approx(&poses[10].value["x"], 0.01);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let path = tmp("bad.mcap");
    let mut log = Logger::create(&path).unwrap();
    assert!(matches!(
        log.add_channel("/x", "s", "not json"),
        Err(LogError::InvalidChannel { .. })
    ));
    assert!(matches!(
        log.add_channel("", "s", "{}"),
        Err(LogError::InvalidChannel { .. })
    ));
    let ch = log.add_channel("/x", "s", "{}").unwrap();
    assert!(matches!(
        log.add_channel("/x", "s", "{}"),
        Err(LogError::InvalidChannel { .. })
    ));
    log.log(ch, 0, &f64::NAN).unwrap(); // JSON null
    assert!(matches!(time_ns(f64::NAN), Err(LogError::BadTime { .. })));
    assert!(matches!(time_ns(-1.0), Err(LogError::BadTime { .. })));
    assert!(matches!(
        time_ns(f64::INFINITY),
        Err(LogError::BadTime { .. })
    ));
    assert_eq!(time_ns(1.5e-3).unwrap(), 1_500_000);
    assert_eq!(time_ns(59.999).unwrap(), 59_999_000_000);
    drop(log);

    let mut bad = common::two_arm_layout();
    bad.arms[1].name = "left".into();
    assert!(RunLog::create(tmp("bad2.mcap"), &bad).is_err());
    let mut no_obs = common::two_arm_layout();
    no_obs.observer = false;
    let mut run = RunLog::create(tmp("bad3.mcap"), &no_obs).unwrap();
    assert!(run.observer(0, &[0.0; 3], &[0.0; 3]).is_err());
    assert!(run
        .joint_state(0, 2, &[0.0; 2], &[0.0; 2], &[0.0; 2])
        .is_err());
    assert!(run
        .joint_state(0, 0, &[0.0; 3], &[0.0; 2], &[0.0; 2])
        .is_err());
    assert!(run.frames(0, &[planar_isometry(0.0, 0.0, 0.0)]).is_err());
    assert!(run
        .control(0, &[0.0; 3], &[0.0; 3], &[0.0; 2], &[0.0; 4])
        .is_err());

    let missing = read(tmp("does_not_exist.mcap"));
    assert!(matches!(missing, Err(LogError::Io { .. })));
    std::fs::write(tmp("garbage.mcap"), b"hello world, not an mcap").unwrap();
    assert!(matches!(
        read(tmp("garbage.mcap")),
        Err(LogError::Mcap { .. })
    ));
}

#[test]
fn spatial_run_uses_spatial_field_names() {
    use coop_log::spatial_pose_fields;
    use nalgebra::{Isometry3, Vector3};
    let arm = ArmSpec::serial(
        "a",
        &["j1", "j2", "j3", "j4", "j5", "j6"],
        &["base", "tip"],
        ObjectSpace::Spatial.grasp_force_names(true),
    );
    let layout = RunLayout {
        space: ObjectSpace::Spatial,
        arms: vec![arm],
        observer: false,
        object_size: [0.1, 0.1, 0.1],
        contacts: Vec::new(),
    };
    let path = tmp("spatial.mcap");
    let mut log = RunLog::create(&path, &layout).unwrap();
    let pose = Isometry3::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.0, 0.0, 0.5));
    let fields = spatial_pose_fields(&pose);
    let six = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    log.object_pose(0, &fields).unwrap();
    assert!(
        log.object_pose(0, &six).is_err(),
        "a spatial pose has 7 fields"
    );
    log.reference(0, &fields, &six, &six).unwrap();
    log.tracking_error(0, &six, &six).unwrap();
    log.control(0, &six, &six, &six, &six).unwrap();
    log.joint_state(0, 0, &six, &six, &six).unwrap();
    log.grasp_forces(0, &six).unwrap();
    log.frames(0, &[pose, Isometry3::identity(), pose]).unwrap();
    log.finish().unwrap();
    drop(log);
    let file = read(&path).unwrap();
    let p = &file.messages(topics::OBJECT_POSE).unwrap()[0].value;
    assert_eq!(p["z"], 3.0);
    approx(&p["qz"], 0.25f64.sin());
    approx(&p["qw"], 0.25f64.cos());
    let c = &file.messages(topics::CONTROL_WRENCH).unwrap()[0].value;
    assert_eq!(c["us"]["tz"], 0.6);
    let e = &file.messages(topics::TRACKING_ERROR).unwrap()[0].value;
    assert_eq!(e["pose"]["rz"], 0.6);
    let g = &file.messages(topics::GRASP_FORCES).unwrap()[0].value;
    assert_eq!(g["a"]["tx"], 0.4);
    let js = &file.messages("/arms/a/joint_state").unwrap()[0].value;
    assert_eq!(js["velocity"]["j6"], 0.6);
    assert!(file.channel(topics::OBSERVER).is_none());
    // tip relative to base (identity) is the full pose.
    let tf = &file.messages(topics::TF).unwrap()[0].value["transforms"][2];
    assert_eq!(tf["parent_frame_id"], "a/base");
    assert_eq!(tf["translation"]["y"], 2.0);
}

/// Arms with different joints (a 7-joint arm beside a 2-joint gripper, as in the Baxter log) get
/// schemas of different names: in one file, a schema name stands for one schema.
#[test]
fn one_schema_per_schema_name() {
    let path = tmp("schemas.mcap");
    let mut layout = common::two_arm_layout();
    layout.arms[1].joints = (1..=7).map(|j| format!("j{j}")).collect();
    let mut log = RunLog::create(&path, &layout).unwrap();
    log.finish().unwrap();
    drop(log);
    let file = read(&path).unwrap();
    let mut by_name: std::collections::BTreeMap<&str, &str> = Default::default();
    for c in file.channels() {
        if let Some(prev) = by_name.insert(&c.schema_name, &c.schema) {
            assert_eq!(
                prev, c.schema,
                "schema `{}` has two definitions",
                c.schema_name
            );
        }
    }
    let left = file.channel(&topics::joint_state("left")).unwrap();
    let right = file.channel(&topics::joint_state("right")).unwrap();
    assert_eq!(left.schema_name, "coop.JointState.left");
    assert_eq!(right.schema_name, "coop.JointState.right");
    assert!(right.schema.contains("\"j7\"") && !left.schema.contains("\"j7\""));
}

/// An arm whose links form a tree (a side link on `l1`) and that carries a description: `/tf`
/// parents follow the tree, the description is one message at t = 0 in Foxglove's
/// `std_msgs/msg/String` shape, and the layout gets a URDF layer reading it.
#[test]
fn robot_description_is_published_once_and_tf_follows_the_link_tree() {
    use nalgebra::Isometry3;
    let urdf = "<robot name=\"r\"><link name=\"a/base\"/><link name=\"a/l1\"/><link name=\"a/side\"/></robot>";
    let mut arm = ArmSpec::serial("a", &["j1"], &["base", "l1", "side"], &["fx", "fy"]);
    arm.parents = vec![None, Some(0), Some(1)];
    arm.chain = vec![0, 1];
    arm.description = Some(urdf.to_string());
    let layout = RunLayout {
        space: ObjectSpace::Planar,
        arms: vec![arm.clone()],
        observer: false,
        object_size: [0.1, 0.1, 0.1],
        contacts: Vec::new(),
    };
    let path = tmp("description.mcap");
    let mut log = RunLog::create(&path, &layout).unwrap();
    let l1 = planar_isometry(0.1, 0.0, 0.5);
    let side = l1 * planar_isometry(0.0, 0.2, 0.0);
    log.frames(5, &[Isometry3::identity(), Isometry3::identity(), l1, side])
        .unwrap();
    let fox = log.foxglove_layout();
    log.finish().unwrap();
    drop(log);
    let file = read(&path).unwrap();
    let topic = topics::robot_description("a");
    let ch = file.channel(&topic).unwrap();
    assert_eq!(ch.schema_name, "std_msgs/msg/String");
    assert_eq!(ch.message_encoding, "json");
    let msgs = file.messages(&topic).unwrap();
    assert_eq!(msgs.len(), 1);
    assert_eq!(msgs[0].log_time, 0);
    assert_eq!(msgs[0].value["data"], urdf);
    let tf = &file.messages(topics::TF).unwrap()[0].value["transforms"];
    let parent_of = |child: &str| {
        tf.as_array()
            .unwrap()
            .iter()
            .find(|t| t["child_frame_id"] == child)
            .map(|t| t["parent_frame_id"].as_str().unwrap().to_string())
            .unwrap()
    };
    assert_eq!(parent_of("a/base"), "world");
    assert_eq!(parent_of("a/l1"), "a/base");
    assert_eq!(parent_of("a/side"), "a/l1");
    // a/side relative to a/l1: the 0.2 m offset along l1's y axis.
    let t = tf
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["child_frame_id"] == "a/side")
        .unwrap();
    approx(&t["translation"]["y"], 0.2);
    let layer = &fox["configById"]["3D!arms"]["layers"]["urdf-a"];
    assert_eq!(layer["layerId"], "foxglove.Urdf");
    assert_eq!(layer["sourceType"], "topic");
    assert_eq!(layer["topic"], topic.as_str());
    assert_eq!(layer["framePrefix"], "");
    let _ = std::fs::remove_file(&path);

    // Parents that do not fit the links are refused, naming the arm and the link.
    for (parents, chain, what) in [
        (vec![None, Some(0)], vec![0], "3 links but 2 parents"),
        (
            vec![None, Some(2), Some(1)],
            vec![0],
            "\"l1\": its parent must be an earlier link",
        ),
        (vec![None, Some(0), Some(1)], vec![3], "chain index 3"),
    ] {
        let mut bad = layout.clone();
        bad.arms[0].parents = parents;
        bad.arms[0].chain = chain;
        let e = RunLog::create(tmp("bad_links.mcap"), &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("arm \"a\"") && e.contains(what), "{e}");
    }
    let _ = std::fs::remove_file(tmp("bad_links.mcap"));
}
