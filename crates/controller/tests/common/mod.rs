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
