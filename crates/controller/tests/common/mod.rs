//! Helpers shared by the controller's integration tests.

/// The shipped model's `stand` keyframe and a zero velocity.
pub fn stand() -> (Vec<f64>, Vec<f64>) {
    let cassie = dynamics::Cassie::shipped().expect("model");
    (cassie.keyframe("stand").expect("stand").to_vec(), vec![0.0; dynamics::cassie::NV])
}

/// The settings text without its lines that set `key`.
pub fn without_line(text: &str, key: &str) -> String {
    text.lines().filter(|l| !l.starts_with(key)).collect::<Vec<_>>().join("\n") + "\n"
}

/// The shipped settings without the kinematic touchdown (`controller.touchdown_height = 0`), for
/// tests that hold one pose: there every foot stays at the ground's height, so that touchdown
/// would end every flight on its first tick.
#[allow(dead_code)] // used by some of the test files only
pub fn held_pose_settings() -> String {
    without_line(controller::DEFAULT_SETTINGS, "touchdown_height").replacen("[controller]\n", "[controller]\ntouchdown_height = 0.0\n", 1)
}
