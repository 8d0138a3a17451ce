//! A spatial scenario (d = 6): two UR5 arms hold the box rigidly and move it along a small circle.
//! Both plants agree and the grasps hold.
use crate::common;

use coop_scenario::Scenario;

fn scenario(plant: &str) -> Scenario {
    let repo = common::example_dir().join("../..");
    let urdf = repo.join("robots/ur5.urdf").display().to_string();
    let object = repo.join("objects/box.toml").display().to_string();
    let text = format!(
        r#"
name = "ur5-pair-{plant}"
gravity = [0.0, 0.0, -9.81]
controller = "ctc"

[object]
file = {object:?}
initial_pose = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0]
initial_pose_error = [0.01, 0.0, -0.01, 0.0, 0.0, 0.02]
initial_velocity = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[[arms]]
name = "left"
urdf = {urdf:?}
base_link = "base_link"
tip_link = "tool0"
base_position = [-0.6, 0.0, 0.0]
grasp = "left"
grasp_kind = "rigid"
initial_joints = [0.0, -1.0, 1.6, -2.2, -1.57, 0.3]

[[arms]]
name = "right"
urdf = {urdf:?}
base_link = "base_link"
tip_link = "tool0"
base_position = [0.6, 0.0, 0.0]
base_rpy = [0.0, 0.0, 3.141592653589793]
grasp = "right"
grasp_kind = "rigid"
initial_joints = [0.0, -1.0, 1.6, -2.2, -1.57, 0.3]

[reference]
kind = "circle"
center = [0.0, 0.0, 0.3]
radius = 0.0
rate = 0.0

[disturbance]
sinusoids = [{{ amplitude = [0.5, 0.5, 0.0, 0.0, 0.0, 0.1], omega = 1.0, phase = [0.0, 1.5707963267948966, 0.0, 0.0, 0.0, 0.0] }}]

[controllers.ctc]
kind = "ctc"
kp = 100.0
kd = 20.0

[controllers.ftismc]
kind = "ftismc"
preset = "tuned"

[simulation]
duration = 1.0
plant = "{plant}"

[logging]
rate = 0.0
"#
    );
    let d = common::tmp(&format!("spatial-{plant}"));
    let p = d.join("ur5.toml");
    std::fs::write(&p, text).unwrap();
    Scenario::load(&p, None).unwrap()
}

#[test]
fn ur5_pair_constrained_and_reduced_agree() {
    for controller in ["ctc", "ftismc"] {
        let run = |plant: &str| {
            let mut s = scenario(plant);
            s.controller = controller.into();
            crate::common::run_traced(&s).unwrap()
        };
        let mut a = run("constrained");
        let mut b = run("reduced");
        let (ta, tb) = crate::common::ok_traces(&mut a, &mut b);
        let mut worst = 0.0f64;
        for (pa, pb) in ta.pose.iter().zip(&tb.pose) {
            assert_eq!(pa.len(), 7);
            let d = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) + (pa[2] - pb[2]).powi(2))
                .sqrt();
            worst = worst.max(d);
        }
        eprintln!(
            "UR5 pair, {controller}: plants differ by {worst:.3e} m; violation {:.3e}; max error {:.3e} → final {:.3e}",
            a.summary.max_constraint_violation, a.summary.max_error_norm_position, a.summary.final_error_norm_position.unwrap()
        );
        assert!(worst < 1e-6);
        assert!(a.summary.max_constraint_violation < 1e-8);
        assert_eq!(a.summary.axes.len(), 6);
        // The controller pulled the 1.4-cm start error in.
        assert!(
            a.summary.final_error_norm_position.unwrap() < 0.5 * a.summary.max_error_norm_position
        );
    }
}
