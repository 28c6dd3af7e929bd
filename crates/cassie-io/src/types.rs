//! Host-side Rust mirrors of Agility's `cassie_out_t` and `cassie_user_in_t` (spec §1).
//!
//! Field order follows the C declarations exactly; Rust names are the C names in snake_case.
//! All types are `#[repr(C)]`, `Copy`, own no heap memory and derive iceoryx2's `ZeroCopySend`,
//! so they can be placed directly in shared memory. `double` fields are `f64` here and travel as
//! `f32` on the wire (see [`crate::wire`]).
//!
//! **No `bool` and no enum** in these types: another process of the same user can write any byte
//! into the shared memory they are copied out of, and a `bool` holding anything but 0 or 1 is
//! undefined behaviour in Rust. Agility's C `bool` fields are [`Flag`] (`u8`) here, valid when 0
//! or 1: [`crate::validate::validate_out`] rejects any other byte, naming the field
//! ([`crate::DecodeError::BadFlag`]); read them through the `bool` accessors. Every bit pattern
//! of every field is a valid Rust value, so copying a sample out of shared memory is sound.
//!
//! The `ZeroCopySend` derive expands to an `unsafe impl` of a marker trait; its soundness rests
//! on the `#[repr(C)]`, self-contained (no pointers, no heap) layout of every type here. The
//! workspace's `unsafe_code = "deny"` does not fire on the derive's expansion (checked with
//! Rust 1.95: `cargo check -p cassie-io` passes without any allowance), so this crate has no
//! `unsafe_code` allowance at all.

use iceoryx2::prelude::ZeroCopySend;

/// A C `bool` as it lies in memory: 0 (false) or 1 (true); any other byte fails validation.
pub type Flag = u8;

/// `true` → 1, `false` → 0.
pub const fn flag(b: bool) -> Flag {
    b as Flag
}

/// Agility's `DiagnosticCodes` (`typedef short`). Kept raw: see [`CassieOut::messages`].
pub type DiagnosticCode = i16;

/// `target_pc_out_t`: the target PC's EtherCAT and CPU status.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct TargetPcOut {
    /// `etherCatStatus[6]`.
    pub ether_cat_status: [i32; 6],
    /// `etherCatNotifications[21]`.
    pub ether_cat_notifications: [i32; 21],
    /// `taskExecutionTime` (s; 2e-4 in simulation).
    pub task_execution_time: f64,
    /// `overloadCounter`: count of overrun cycles.
    pub overload_counter: u32,
    /// `cpuTemperature` (°C).
    pub cpu_temperature: f64,
}

/// `battery_out_t`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct BatteryOut {
    /// `dataGood`: the BMS data is valid.
    pub data_good: Flag,
    /// `stateOfCharge` (fraction, 1 = full).
    pub state_of_charge: f64,
    /// `voltage[12]`: cell voltages (V).
    pub voltage: [f64; 12],
    /// `current` (A).
    pub current: f64,
    /// `temperature[4]` (°C).
    pub temperature: [f64; 4],
}

/// `radio_out_t`: the RC receiver (Taranis mapping, spec §5).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct RadioOut {
    /// `radioReceiverSignalGood`.
    pub radio_receiver_signal_good: Flag,
    /// `receiverMedullaSignalGood`.
    pub receiver_medulla_signal_good: Flag,
    /// `channel[16]`, each in [−1, 1]; 3-position switches read −1/0/1. Channel 8 (SA) is the
    /// motor-enable / STO switch: Agility's core zeroes all torques unless it is exactly 1.
    pub channel: [f64; 16],
}

/// `vectornav_out_t`: the pelvis IMU. Axes are the pelvis axes; the IMU site is at
/// (0.03155, 0, −0.07996) m in the pelvis frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct VectorNavOut {
    /// `dataGood`.
    pub data_good: Flag,
    /// `vpeStatus`: VectorNav VPE status bits.
    pub vpe_status: u16,
    /// `pressure` (kPa; 101.325 in simulation).
    pub pressure: f64,
    /// `temperature` (°C).
    pub temperature: f64,
    /// `magneticField[3]`, body frame (units unstated by Agility).
    pub magnetic_field: [f64; 3],
    /// `angularVelocity[3]` (rad/s), body (pelvis) frame.
    pub angular_velocity: [f64; 3],
    /// `linearAcceleration[3]` (m/s²), body frame, gravity included: ≈ (0, 0, +9.81) level at rest.
    pub linear_acceleration: [f64; 3],
    /// `orientation[4]`: quaternion [w, x, y, z], pelvis relative to a z-up world.
    pub orientation: [f64; 4],
}

/// `cassie_pelvis_out_t`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct PelvisOut {
    /// `targetPc`.
    pub target_pc: TargetPcOut,
    /// `battery`.
    pub battery: BatteryOut,
    /// `radio`.
    pub radio: RadioOut,
    /// `vectorNav`.
    pub vector_nav: VectorNavOut,
    /// `medullaCounter`.
    pub medulla_counter: u8,
    /// `medullaCpuLoad`.
    pub medulla_cpu_load: u16,
    /// `bleederState`.
    pub bleeder_state: Flag,
    /// `leftReedSwitchState`.
    pub left_reed_switch_state: Flag,
    /// `rightReedSwitchState`.
    pub right_reed_switch_state: Flag,
    /// `vtmTemperature` (°C).
    pub vtm_temperature: f64,
}

/// `elmo_out_t`: one motor drive. Position, velocity and torque are **joint side** (output of
/// the gearbox): rad, rad/s, N·m.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct ElmoOut {
    /// `statusWord` (CiA-402; 0x0637 = operation enabled, bit 3 = fault).
    pub status_word: u16,
    /// `position` (rad, joint side; zero as MuJoCo's qpos).
    pub position: f64,
    /// `velocity` (rad/s, joint side).
    pub velocity: f64,
    /// `torque` (N·m, joint side): the torque actually applied.
    pub torque: f64,
    /// `driveTemperature` (°C).
    pub drive_temperature: f64,
    /// `dcLinkVoltage` (V).
    pub dc_link_voltage: f64,
    /// `torqueLimit` (N·m, joint side): Agility's core clamps commands to ± this.
    pub torque_limit: f64,
    /// `gearRatio` (motor turns per joint turn).
    pub gear_ratio: f64,
}

/// `cassie_joint_out_t`: one absolute joint encoder, output side.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct JointOut {
    /// `position` (rad).
    pub position: f64,
    /// `velocity` (rad/s, IIR-filtered).
    pub velocity: f64,
}

/// `cassie_leg_out_t`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct LegOut {
    /// `hipRollDrive`.
    pub hip_roll_drive: ElmoOut,
    /// `hipYawDrive`.
    pub hip_yaw_drive: ElmoOut,
    /// `hipPitchDrive`.
    pub hip_pitch_drive: ElmoOut,
    /// `kneeDrive`.
    pub knee_drive: ElmoOut,
    /// `footDrive` (the toe motor).
    pub foot_drive: ElmoOut,
    /// `shinJoint`: knee-spring deflection (model `knee_joint_*`), ±20°.
    pub shin_joint: JointOut,
    /// `tarsusJoint`: the ankle (model `ankle_joint_*`), 50…170°.
    pub tarsus_joint: JointOut,
    /// `footJoint`: the toe joint the foot motor drives (model `toe_*`).
    pub foot_joint: JointOut,
    /// `medullaCounter`.
    pub medulla_counter: u8,
    /// `medullaCpuLoad`.
    pub medulla_cpu_load: u16,
    /// `reedSwitchState`.
    pub reed_switch_state: Flag,
}

impl LegOut {
    /// The five drives in Agility's motor order: hip roll, hip yaw, hip pitch, knee, foot.
    pub fn drives(&self) -> [&ElmoOut; 5] {
        [&self.hip_roll_drive, &self.hip_yaw_drive, &self.hip_pitch_drive, &self.knee_drive, &self.foot_drive]
    }
    /// Mutable form of [`LegOut::drives`].
    pub fn drives_mut(&mut self) -> [&mut ElmoOut; 5] {
        [&mut self.hip_roll_drive, &mut self.hip_yaw_drive, &mut self.hip_pitch_drive, &mut self.knee_drive, &mut self.foot_drive]
    }
    /// The three joint encoders in Agility's order: shin, tarsus, foot.
    pub fn joints(&self) -> [&JointOut; 3] {
        [&self.shin_joint, &self.tarsus_joint, &self.foot_joint]
    }
}

/// `cassie_out_t`: everything the robot reports each 0.5 ms.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct CassieOut {
    /// `pelvis`.
    pub pelvis: PelvisOut,
    /// `leftLeg`.
    pub left_leg: LegOut,
    /// `rightLeg`.
    pub right_leg: LegOut,
    /// `isCalibrated`: hip and knee motor angles are valid only when true.
    pub is_calibrated: Flag,
    /// `messages[4]`: active diagnostic codes. Kept **raw**: Agility's unpack maps codes it does
    /// not know to 0, but the spec does not list every known code, so this crate passes the
    /// value through and leaves interpretation (see [`crate::diagnostic`]) to the caller.
    pub messages: [DiagnosticCode; 4],
}

impl RadioOut {
    /// Both radio signal flags are exactly 1 (`radioReceiverSignalGood`, `receiverMedullaSignalGood`).
    pub fn signals_good(&self) -> bool {
        self.radio_receiver_signal_good == 1 && self.receiver_medulla_signal_good == 1
    }
}

/// The C names of every [`Flag`] of `cassie_out_t`, in [`CassieOut::flags`] order.
pub const FLAG_NAMES: [&str; 10] = [
    "pelvis.battery.dataGood",
    "pelvis.radio.radioReceiverSignalGood",
    "pelvis.radio.receiverMedullaSignalGood",
    "pelvis.vectorNav.dataGood",
    "pelvis.bleederState",
    "pelvis.leftReedSwitchState",
    "pelvis.rightReedSwitchState",
    "leftLeg.reedSwitchState",
    "rightLeg.reedSwitchState",
    "isCalibrated",
];

impl CassieOut {
    /// `isCalibrated` is exactly 1.
    pub fn calibrated(&self) -> bool {
        self.is_calibrated == 1
    }

    /// Every [`Flag`] byte, named by [`FLAG_NAMES`] at the same index.
    pub fn flags(&self) -> [Flag; 10] {
        let p = &self.pelvis;
        [
            p.battery.data_good,
            p.radio.radio_receiver_signal_good,
            p.radio.receiver_medulla_signal_good,
            p.vector_nav.data_good,
            p.bleeder_state,
            p.left_reed_switch_state,
            p.right_reed_switch_state,
            self.left_leg.reed_switch_state,
            self.right_leg.reed_switch_state,
            self.is_calibrated,
        ]
    }

    /// Mutable references to every [`Flag`], in [`FLAG_NAMES`] order (tests, simulators).
    pub fn flags_mut(&mut self) -> [&mut Flag; 10] {
        let p = &mut self.pelvis;
        [
            &mut p.battery.data_good,
            &mut p.radio.radio_receiver_signal_good,
            &mut p.radio.receiver_medulla_signal_good,
            &mut p.vector_nav.data_good,
            &mut p.bleeder_state,
            &mut p.left_reed_switch_state,
            &mut p.right_reed_switch_state,
            &mut self.left_leg.reed_switch_state,
            &mut self.right_leg.reed_switch_state,
            &mut self.is_calibrated,
        ]
    }

    /// The ten drives in Agility's motor order (left roll, yaw, pitch, knee, foot, then right).
    pub fn motors(&self) -> [&ElmoOut; 10] {
        let [a, b, c, d, e] = self.left_leg.drives();
        let [f, g, h, i, j] = self.right_leg.drives();
        [a, b, c, d, e, f, g, h, i, j]
    }

    /// The simulator's defaults (spec §4, OSU `cassie_out_init`): drives enabled (0x0637), 48 V,
    /// 30 °C; battery 12 × 4.2 V, full, 30 °C; CPU 60 °C, VTM 40 °C; level IMU (w = 1,
    /// accel z = 9.81); radio signals good and channel 8 (SA, motor enable) = 1; calibrated; gear ratios and torque limits per motor. Joint positions zero.
    pub fn sim_default() -> Self {
        let mut o = Self::default();
        let t = &mut o.pelvis.target_pc;
        t.ether_cat_status[1] = 8;
        t.ether_cat_status[4] = 1;
        t.task_execution_time = 2e-4;
        t.cpu_temperature = 60.0;
        let b = &mut o.pelvis.battery;
        b.data_good = 1;
        b.state_of_charge = 1.0;
        b.voltage = [4.2; 12];
        b.temperature = [30.0; 4];
        o.pelvis.radio.radio_receiver_signal_good = 1;
        o.pelvis.radio.receiver_medulla_signal_good = 1;
        o.pelvis.radio.channel[8] = 1.0; // SA: motors enabled
        o.pelvis.vector_nav.data_good = 1;
        o.pelvis.vector_nav.pressure = 101.325;
        o.pelvis.vector_nav.temperature = 25.0;
        o.pelvis.vector_nav.orientation = [1.0, 0.0, 0.0, 0.0];
        o.pelvis.vector_nav.linear_acceleration = [0.0, 0.0, 9.81];
        o.pelvis.medulla_counter = 1;
        o.pelvis.medulla_cpu_load = 159;
        o.pelvis.vtm_temperature = 40.0;
        for leg in [&mut o.left_leg, &mut o.right_leg] {
            for (k, d) in leg.drives_mut().into_iter().enumerate() {
                d.status_word = 0x0637;
                d.dc_link_voltage = 48.0;
                d.drive_temperature = 30.0;
                d.gear_ratio = crate::model::GEAR_RATIO[k];
                d.torque_limit = crate::model::TORQUE_LIMIT[k];
            }
            leg.medulla_counter = 1;
            leg.medulla_cpu_load = 94;
        }
        o.is_calibrated = 1;
        o
    }
}

/// `cassie_user_in_t`: the user controller's command, sent every 0.5 ms.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct CassieUserIn {
    /// `torque[10]`: **joint-side** (output) torques, N·m, in motor order (left roll, yaw, pitch,
    /// knee, foot, then right); positive acts in the positive joint direction.
    pub torque: [f64; 10],
    /// `telemetry[9]`: forwarded by Agility's core to radio telemetry channels 5..13.
    pub telemetry: [i16; 9],
}

/// Compile-time check that the message types stay `Copy` (no heap, no drop glue).
const _: () = {
    const fn ensure_copy<T: Copy>() {}
    ensure_copy::<CassieOut>();
    ensure_copy::<CassieUserIn>();
};
