//! Gait modes and foot sides.

use serde::Deserialize;

/// A foot (or leg) of the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Left foot (+y of the pelvis).
    Left,
    /// Right foot (−y of the pelvis).
    Right,
}

impl Side {
    /// The other foot.
    #[must_use]
    pub const fn other(self) -> Self {
        match self {
            Self::Left => Self::Right,
            Self::Right => Self::Left,
        }
    }

    /// +1 for the left foot, −1 for the right: the sign of lateral offsets in the yaw frame.
    #[must_use]
    pub const fn lateral_sign(self) -> f64 {
        match self {
            Self::Left => 1.0,
            Self::Right => -1.0,
        }
    }

    /// Index into `[left, right]` arrays: 0 for left, 1 for right.
    #[must_use]
    pub const fn index(self) -> usize {
        match self {
            Self::Left => 0,
            Self::Right => 1,
        }
    }
}

/// Running gait mode. The cycle is LS → LF → RS → RF → LS; a flight is named after the stance it
/// follows ("LeftFlight" comes after left stance), as in the authors' contact scheduler
/// (controller-spec §1.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Left foot on the ground, right foot swinging.
    LeftStance,
    /// Both feet in the air after a left stance.
    LeftFlight,
    /// Right foot on the ground, left foot swinging.
    RightStance,
    /// Both feet in the air after a right stance.
    RightFlight,
}

impl Mode {
    /// The four modes in cycle order, starting with left stance.
    pub const CYCLE: [Mode; 4] = [Mode::LeftStance, Mode::LeftFlight, Mode::RightStance, Mode::RightFlight];

    /// Position in [`Mode::CYCLE`] (LS 0, LF 1, RS 2, RF 3). Not the authors' enum values
    /// (kLeftStance 0, kRightStance 1, kLeftFlight 2, kRightFlight 3).
    #[must_use]
    pub const fn cycle_index(self) -> usize {
        match self {
            Self::LeftStance => 0,
            Self::LeftFlight => 1,
            Self::RightStance => 2,
            Self::RightFlight => 3,
        }
    }

    /// The mode `steps` places later in the cycle (negative: earlier).
    #[must_use]
    pub const fn advance(self, steps: i64) -> Self {
        Self::CYCLE[(self.cycle_index() as i64 + steps).rem_euclid(4) as usize]
    }

    /// The next mode in the cycle.
    #[must_use]
    pub const fn next(self) -> Self {
        self.advance(1)
    }

    /// Whether this is a stance (one foot nominally on the ground).
    #[must_use]
    pub const fn is_stance(self) -> bool {
        matches!(self, Self::LeftStance | Self::RightStance)
    }

    /// The stance foot, `None` in a flight.
    #[must_use]
    pub const fn stance_side(self) -> Option<Side> {
        match self {
            Self::LeftStance => Some(Side::Left),
            Self::RightStance => Some(Side::Right),
            Self::LeftFlight | Self::RightFlight => None,
        }
    }

    /// The foot of the most recent stance: itself in a stance, the one before in a flight.
    #[must_use]
    pub const fn last_stance_side(self) -> Side {
        match self {
            Self::LeftStance | Self::LeftFlight => Side::Left,
            Self::RightStance | Self::RightFlight => Side::Right,
        }
    }

    /// The foot of the next stance to be entered (the next nominal touchdown).
    #[must_use]
    pub const fn next_stance_side(self) -> Side {
        self.last_stance_side().other()
    }

    /// Nominal contact `[left, right]`: exactly the stance foot, none in a flight.
    #[must_use]
    pub const fn contacts(self) -> [bool; 2] {
        match self {
            Self::LeftStance => [true, false],
            Self::RightStance => [false, true],
            Self::LeftFlight | Self::RightFlight => [false, false],
        }
    }

    /// Whether `side` is nominally on the ground.
    #[must_use]
    pub const fn in_contact(self, side: Side) -> bool {
        self.contacts()[side.index()]
    }

    /// Swing feet `[left, right]`: every foot not nominally in contact (both in a flight), i.e.
    /// the feet whose swing trajectory is tracked (controller-spec §1.3: the left foot is tracked
    /// in RS, LF and RF).
    #[must_use]
    pub const fn swing_feet(self) -> [bool; 2] {
        let c = self.contacts();
        [!c[0], !c[1]]
    }

    /// Whether `side` is swinging (not nominally in contact).
    #[must_use]
    pub const fn is_swing(self, side: Side) -> bool {
        !self.in_contact(side)
    }
}
