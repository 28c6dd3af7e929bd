//! The allocation-free JSON writer: valid JSON, exact round trip of floats, null for non-finite.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use mcap_log::{JsonObject, write_f64s};

#[test]
fn floats_round_trip_exactly() {
    let values = [0.0, -0.0, 1.0, 0.1, 1e-7, 1e300, -2.5e-308, f64::MAX, f64::MIN_POSITIVE, std::f64::consts::PI];
    let mut out = Vec::new();
    write_f64s(&mut out, &values);
    serde_json::from_slice::<Vec<f64>>(&out).expect("valid JSON");
    // Parse the text with std's correctly rounded parser (as Python's json does; serde_json's
    // parser without `float_roundtrip` may be 1 ulp off near the subnormals).
    let text = std::str::from_utf8(&out).expect("utf-8");
    let back: Vec<f64> = text.trim_matches(['[', ']']).split(',').map(|t| t.parse().expect("a number")).collect();
    assert_eq!(back.len(), values.len());
    for (a, b) in values.iter().zip(&back) {
        assert_eq!(a.to_bits(), b.to_bits(), "{a} → {b}");
    }
}

#[test]
fn non_finite_is_null_and_object_is_valid() {
    let mut out = Vec::new();
    JsonObject::new(&mut out)
        .f64s("x", &[f64::NAN, f64::INFINITY, 1.0])
        .i64("n", -3)
        .u64("big", u64::MAX)
        .str("mode", "left_stance")
        .f64_rows::<2>("empty", &[])
        .end();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("valid JSON");
    assert_eq!(v["x"], serde_json::json!([null, null, 1.0]));
    assert_eq!(v["n"], -3);
    assert_eq!(v["big"], u64::MAX);
    assert_eq!(v["mode"], "left_stance");
    assert_eq!(v["empty"], serde_json::json!([]));
}
