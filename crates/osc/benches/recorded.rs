//! OSC inputs recorded from simulated running (`benchmarks/record_osc_states.py` writes
//! `running_states.jsonl`), and the shipped controller's OSC, for the bench and the timing example.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use osc::{Osc, OscInput, Reference, Stance};
use serde::Deserialize;

/// One recorded tick's OSC input.
#[derive(Deserialize)]
pub struct State {
    /// Commanded speed of the run (m/s).
    pub speed: f64,
    /// Configuration (23).
    pub q: Vec<f64>,
    /// Velocity (22).
    pub v: Vec<f64>,
    /// FSM mode: 0 LS, 1 LF, 2 RS, 3 RF.
    pub mode: usize,
    /// Projection blend α.
    pub alpha: f64,
    /// Impact foot of the projection, −1 none.
    pub impact_foot: i64,
    references: Vec<Vec<f64>>,
    /// The references as the OSC takes them.
    #[serde(skip)]
    pub refs: Vec<Reference>,
}

impl State {
    /// Feet carrying contact forces in this mode.
    pub fn stance(&self) -> Stance {
        match self.mode {
            0 => Stance::Left,
            2 => Stance::Right,
            _ => Stance::Flight,
        }
    }
    /// The OSC input of this tick.
    pub fn input(&self) -> OscInput<'_> {
        OscInput {
            q: &self.q,
            v: &self.v,
            mode: self.mode,
            stance: self.stance(),
            references: &self.refs,
            alpha: self.alpha,
            impact_foot: usize::try_from(self.impact_foot).ok(),
            dt: 1e-3,
        }
    }
}

/// Names of the FSM modes, by index.
pub const MODE_NAMES: [&str; 4] = ["left stance", "left flight", "right stance", "right flight"];

/// The recorded states, in time order.
pub fn load() -> Result<Vec<State>, Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/running_states.jsonl");
    let text = std::fs::read_to_string(path)?;
    let mut states = Vec::new();
    for (k, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
        let mut s: State = serde_json::from_str(line).map_err(|e| format!("{path}:{}: {e}", k + 1))?;
        s.refs = s
            .references
            .iter()
            .map(|r| {
                if r.len() != 15 {
                    return Err(format!("{path}:{}: a reference has {} numbers, not 15", k + 1, r.len()));
                }
                Ok(Reference {
                    y: Vector3::new(r[0], r[1], r[2]),
                    ydot: Vector3::new(r[3], r[4], r[5]),
                    yddot: Vector3::new(r[6], r[7], r[8]),
                    orientation: UnitQuaternion::from_quaternion(Quaternion::new(r[9], r[10], r[11], r[12])),
                    weight_scale: r[13],
                    gain_scale: r[14],
                })
            })
            .collect::<Result<_, _>>()?;
        states.push(s);
    }
    Ok(states)
}

/// The shipped controller's OSC (its settings and objective gains), optionally with constraint
/// screening off.
pub fn shipped_osc(screen_constraints: bool) -> Result<(dynamics::Cassie, Osc), Box<dyn std::error::Error>> {
    let c = controller::Controller::shipped()?;
    let settings = osc::OscSettings { screen_constraints, ..c.osc().settings().clone() };
    let osc = Osc::new(c.cassie(), settings, c.osc().objectives().to_vec())?;
    Ok((c.cassie().clone(), osc))
}
