//! Contact detection from spring deflections (controller-spec §5), with hysteresis, a minimum
//! dwell and optional fusion with the gait FSM's expected contact.

use crate::settings::{ContactFusion, ContactSettings};
use crate::state::MAX_CONTACTS;

/// Per-foot contact detector. A foot becomes sensed-in-contact when knee deflection <
/// `knee_threshold` AND heel deflection < `heel_threshold`; it is released when either rises
/// above its threshold + `release_margin`. A state change is allowed only after the current
/// state has been held `min_dwell_ticks` ticks. Allocation-free.
#[derive(Clone, Copy, Debug)]
pub struct ContactDetector {
    settings: ContactSettings,
    sensed: [bool; MAX_CONTACTS],
    held_ticks: [u32; MAX_CONTACTS],
    output: [bool; MAX_CONTACTS],
}

impl ContactDetector {
    /// A detector with every foot out of contact.
    pub fn new(settings: ContactSettings) -> Result<Self, crate::EstimatorError> {
        settings.validate()?;
        Ok(Self { settings, sensed: [false; MAX_CONTACTS], held_ticks: [u32::MAX; MAX_CONTACTS], output: [false; MAX_CONTACTS] })
    }

    /// Back to every foot out of contact, as [`ContactDetector::new`] leaves it.
    pub fn reset(&mut self) {
        self.sensed = [false; MAX_CONTACTS];
        self.held_ticks = [u32::MAX; MAX_CONTACTS];
        self.output = [false; MAX_CONTACTS];
    }

    /// One tick. `knee`, `heel`: spring deflections per foot (rad, left then right);
    /// `expected`: the FSM's expected contact per foot (ignored for `SensedOnly`).
    /// Non-finite deflections count as "not compressed". Returns the fused contact flags.
    pub fn update(&mut self, knee: [f64; MAX_CONTACTS], heel: [f64; MAX_CONTACTS], expected: [bool; MAX_CONTACTS]) -> [bool; MAX_CONTACTS] {
        let s = &self.settings;
        for i in 0..MAX_CONTACTS {
            let raw = if self.sensed[i] {
                // Released only when a spring clearly unloads (NaN comparisons are false → release).
                knee[i] <= s.knee_threshold + s.release_margin && heel[i] <= s.heel_threshold + s.release_margin
            } else {
                knee[i] < s.knee_threshold && heel[i] < s.heel_threshold
            };
            self.held_ticks[i] = self.held_ticks[i].saturating_add(1);
            if raw != self.sensed[i] && self.held_ticks[i] >= s.min_dwell_ticks {
                self.sensed[i] = raw;
                self.held_ticks[i] = 0;
            }
            self.output[i] = match s.fusion {
                ContactFusion::SensedOnly => self.sensed[i],
                ContactFusion::SensedAndExpected => self.sensed[i] && expected[i],
                ContactFusion::SensedOrExpected => self.sensed[i] || expected[i],
            };
        }
        self.output
    }

    /// The last fused contact flags.
    pub fn contacts(&self) -> [bool; MAX_CONTACTS] {
        self.output
    }

    /// The last sensed (unfused) contact flags.
    pub fn sensed(&self) -> [bool; MAX_CONTACTS] {
        self.sensed
    }
}
