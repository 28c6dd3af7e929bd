//! Allocation-free JSON output into a reused buffer (the writer thread's scratch).
//!
//! Numbers use `serde_json`'s shortest round-trip formatting (`1.0`, `0.1`, `1e-7`; about 4×
//! faster than `{:?}`, measured 1.6 µs against 5.7 µs for 84 floats); non-finite values (NaN, ±∞)
//! have no JSON form and are written as `null`, which the Python reader turns back into NaN. Keys are written verbatim: they must be plain identifiers
//! without quotes or backslashes (checked by `debug_assert!`).

use std::io::Write as _;

/// Appends one `f64` as a JSON number (`null` when not finite).
pub fn write_f64(out: &mut Vec<u8>, v: f64) {
    // serde_json writes `null` for non-finite values; writing into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *out, &v);
}

/// Appends a slice of `f64` as a JSON array.
pub fn write_f64s(out: &mut Vec<u8>, vs: &[f64]) {
    out.push(b'[');
    for (i, &v) in vs.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        write_f64(out, v);
    }
    out.push(b']');
}

/// Builder of one JSON object, written straight into `out`.
///
/// ```
/// let mut out = Vec::new();
/// mcap_log::JsonObject::new(&mut out)
///     .u64("tick", 7)
///     .f64s("q", &[0.5, f64::NAN])
///     .f64_rows("feet", &[[1.0, 2.0], [3.0, 4.0]])
///     .bool("ok", true)
///     .end();
/// assert_eq!(out, br#"{"tick":7,"q":[0.5,null],"feet":[[1.0,2.0],[3.0,4.0]],"ok":true}"#);
/// ```
pub struct JsonObject<'a> {
    out: &'a mut Vec<u8>,
    first: bool,
}

impl<'a> JsonObject<'a> {
    /// Opens an object (`{`) at the end of `out`.
    pub fn new(out: &'a mut Vec<u8>) -> Self {
        out.push(b'{');
        Self { out, first: true }
    }

    fn key(&mut self, key: &str) -> &mut Vec<u8> {
        debug_assert!(!key.contains(['"', '\\']), "JSON key {key:?} needs escaping");
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
        self.out.push(b'"');
        self.out.extend_from_slice(key.as_bytes());
        self.out.extend_from_slice(b"\":");
        self.out
    }

    /// Field with an `f64` value (`null` when not finite).
    pub fn f64(&mut self, key: &str, v: f64) -> &mut Self {
        write_f64(self.key(key), v);
        self
    }

    /// Field with an array of `f64`.
    pub fn f64s(&mut self, key: &str, vs: &[f64]) -> &mut Self {
        write_f64s(self.key(key), vs);
        self
    }

    /// Field with an array of fixed-size rows (a matrix, row-major; Python reads it as 2-D).
    pub fn f64_rows<const N: usize>(&mut self, key: &str, rows: &[[f64; N]]) -> &mut Self {
        let out = self.key(key);
        out.push(b'[');
        for (i, row) in rows.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            write_f64s(out, row);
        }
        out.push(b']');
        self
    }

    /// Field with an unsigned integer (counters, enum discriminants). Note that JSON readers
    /// that parse numbers as `f64` (JavaScript, Foxglove) are exact only below 2^53.
    pub fn u64(&mut self, key: &str, v: u64) -> &mut Self {
        let _ = write!(self.key(key), "{v}");
        self
    }

    /// Field with a signed integer.
    pub fn i64(&mut self, key: &str, v: i64) -> &mut Self {
        let _ = write!(self.key(key), "{v}");
        self
    }

    /// Field with a boolean.
    pub fn bool(&mut self, key: &str, v: bool) -> &mut Self {
        let text: &[u8] = if v { b"true" } else { b"false" };
        self.key(key).extend_from_slice(text);
        self
    }

    /// Field with a string that needs no escaping (an enum's name, a `&'static str` label).
    pub fn str(&mut self, key: &str, v: &str) -> &mut Self {
        debug_assert!(!v.contains(['"', '\\']) && !v.contains(char::is_control), "{v:?} needs escaping");
        let out = self.key(key);
        out.push(b'"');
        out.extend_from_slice(v.as_bytes());
        out.push(b'"');
        self
    }

    /// Closes the object (`}`).
    pub fn end(&mut self) {
        self.out.push(b'}');
    }
}
