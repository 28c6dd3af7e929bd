//! Agility's packed wire format (spec §2): fields in declaration order, no padding,
//! little-endian; every `double` travels as IEEE-754 `f32` (a C cast: NaN stays NaN, overflow
//! gives ±inf; unpacking widens exactly); integers keep their C width; `bool` is one byte and any
//! non-zero byte unpacks as `true`.
//!
//! `encode*` never fails. `decode` checks the length and then [`crate::validate`]s the values;
//! `decode_unchecked` only unpacks.

use crate::types::*;
use crate::validate::{DecodeError, OutLimits, validate_out, validate_user_in};

/// Packed length of `cassie_out_t` (bytes).
pub const CASSIE_OUT_PACKED_LEN: usize = 697;
/// Packed length of `cassie_user_in_t` (bytes).
pub const CASSIE_USER_IN_PACKED_LEN: usize = 58;

/// Sequential little-endian writer over a fixed buffer. Writes past the end are ignored (they
/// cannot happen for the fixed layouts here; the tests check the final position).
struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn bytes<const N: usize>(&mut self, b: [u8; N]) {
        if let Some(dst) = self.buf.get_mut(self.pos..self.pos + N) {
            dst.copy_from_slice(&b);
        }
        self.pos += N;
    }
    fn f(&mut self, x: f64) {
        self.bytes((x as f32).to_le_bytes());
    }
    fn fs(&mut self, xs: &[f64]) {
        xs.iter().for_each(|&x| self.f(x));
    }
    /// A C `bool` ([`crate::types::Flag`]): the byte as it is (validation judges it).
    fn b(&mut self, x: u8) {
        self.bytes([x]);
    }
    fn u8(&mut self, x: u8) {
        self.bytes([x]);
    }
    fn u16(&mut self, x: u16) {
        self.bytes(x.to_le_bytes());
    }
    fn i16(&mut self, x: i16) {
        self.bytes(x.to_le_bytes());
    }
    fn u32(&mut self, x: u32) {
        self.bytes(x.to_le_bytes());
    }
    fn i32(&mut self, x: i32) {
        self.bytes(x.to_le_bytes());
    }
}

/// Sequential little-endian reader; reads past the end give zeros (cannot happen, see [`Writer`]).
struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn bytes<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        if let Some(src) = self.buf.get(self.pos..self.pos + N) {
            out.copy_from_slice(src);
        }
        self.pos += N;
        out
    }
    fn f(&mut self) -> f64 {
        f64::from(f32::from_le_bytes(self.bytes()))
    }
    fn fs<const N: usize>(&mut self) -> [f64; N] {
        let mut out = [0.0; N];
        out.iter_mut().for_each(|x| *x = self.f());
        out
    }
    /// A C `bool` ([`crate::types::Flag`]): the raw byte, judged by validation (0 or 1).
    fn b(&mut self) -> u8 {
        self.bytes::<1>()[0]
    }
    fn u8(&mut self) -> u8 {
        self.bytes::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.bytes())
    }
    fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.bytes())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.bytes())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.bytes())
    }
}

fn put_elmo(w: &mut Writer, d: &ElmoOut) {
    w.u16(d.status_word);
    w.fs(&[d.position, d.velocity, d.torque, d.drive_temperature, d.dc_link_voltage, d.torque_limit, d.gear_ratio]);
}

fn get_elmo(r: &mut Reader) -> ElmoOut {
    ElmoOut {
        status_word: r.u16(),
        position: r.f(),
        velocity: r.f(),
        torque: r.f(),
        drive_temperature: r.f(),
        dc_link_voltage: r.f(),
        torque_limit: r.f(),
        gear_ratio: r.f(),
    }
}

fn put_leg(w: &mut Writer, l: &LegOut) {
    l.drives().into_iter().for_each(|d| put_elmo(w, d));
    for j in l.joints() {
        w.f(j.position);
        w.f(j.velocity);
    }
    w.u8(l.medulla_counter);
    w.u16(l.medulla_cpu_load);
    w.b(l.reed_switch_state);
}

fn get_joint(r: &mut Reader) -> JointOut {
    JointOut { position: r.f(), velocity: r.f() }
}

fn get_leg(r: &mut Reader) -> LegOut {
    LegOut {
        hip_roll_drive: get_elmo(r),
        hip_yaw_drive: get_elmo(r),
        hip_pitch_drive: get_elmo(r),
        knee_drive: get_elmo(r),
        foot_drive: get_elmo(r),
        shin_joint: get_joint(r),
        tarsus_joint: get_joint(r),
        foot_joint: get_joint(r),
        medulla_counter: r.u8(),
        medulla_cpu_load: r.u16(),
        reed_switch_state: r.b(),
    }
}

fn put_pelvis(w: &mut Writer, p: &PelvisOut) {
    let t = &p.target_pc;
    t.ether_cat_status.iter().for_each(|&x| w.i32(x));
    t.ether_cat_notifications.iter().for_each(|&x| w.i32(x));
    w.f(t.task_execution_time);
    w.u32(t.overload_counter);
    w.f(t.cpu_temperature);
    let b = &p.battery;
    w.b(b.data_good);
    w.f(b.state_of_charge);
    w.fs(&b.voltage);
    w.f(b.current);
    w.fs(&b.temperature);
    w.b(p.radio.radio_receiver_signal_good);
    w.b(p.radio.receiver_medulla_signal_good);
    w.fs(&p.radio.channel);
    let v = &p.vector_nav;
    w.b(v.data_good);
    w.u16(v.vpe_status);
    w.f(v.pressure);
    w.f(v.temperature);
    w.fs(&v.magnetic_field);
    w.fs(&v.angular_velocity);
    w.fs(&v.linear_acceleration);
    w.fs(&v.orientation);
    w.u8(p.medulla_counter);
    w.u16(p.medulla_cpu_load);
    w.b(p.bleeder_state);
    w.b(p.left_reed_switch_state);
    w.b(p.right_reed_switch_state);
    w.f(p.vtm_temperature);
}

fn get_pelvis(r: &mut Reader) -> PelvisOut {
    let mut target_pc = TargetPcOut::default();
    target_pc.ether_cat_status.iter_mut().for_each(|x| *x = r.i32());
    target_pc.ether_cat_notifications.iter_mut().for_each(|x| *x = r.i32());
    target_pc.task_execution_time = r.f();
    target_pc.overload_counter = r.u32();
    target_pc.cpu_temperature = r.f();
    let battery = BatteryOut { data_good: r.b(), state_of_charge: r.f(), voltage: r.fs(), current: r.f(), temperature: r.fs() };
    let radio = RadioOut { radio_receiver_signal_good: r.b(), receiver_medulla_signal_good: r.b(), channel: r.fs() };
    let vector_nav = VectorNavOut {
        data_good: r.b(),
        vpe_status: r.u16(),
        pressure: r.f(),
        temperature: r.f(),
        magnetic_field: r.fs(),
        angular_velocity: r.fs(),
        linear_acceleration: r.fs(),
        orientation: r.fs(),
    };
    PelvisOut {
        target_pc,
        battery,
        radio,
        vector_nav,
        medulla_counter: r.u8(),
        medulla_cpu_load: r.u16(),
        bleeder_state: r.b(),
        left_reed_switch_state: r.b(),
        right_reed_switch_state: r.b(),
        vtm_temperature: r.f(),
    }
}

impl CassieOut {
    /// Packs into Agility's 697-byte layout (spec §2.1), in place.
    pub fn encode_to(&self, out: &mut [u8; CASSIE_OUT_PACKED_LEN]) {
        let mut w = Writer { buf: out, pos: 0 };
        put_pelvis(&mut w, &self.pelvis);
        put_leg(&mut w, &self.left_leg);
        put_leg(&mut w, &self.right_leg);
        w.b(self.is_calibrated);
        self.messages.iter().for_each(|&m| w.i16(m));
        debug_assert_eq!(w.pos, CASSIE_OUT_PACKED_LEN);
    }

    /// Packs into a new array (on the stack; no heap).
    #[must_use = "Did you mean encode_to()?"]
    pub fn encode(&self) -> [u8; CASSIE_OUT_PACKED_LEN] {
        let mut out = [0u8; CASSIE_OUT_PACKED_LEN];
        self.encode_to(&mut out);
        out
    }

    /// Unpacks without any value check (bools: non-zero is true; codes kept raw).
    pub fn decode_unchecked(bytes: &[u8; CASSIE_OUT_PACKED_LEN]) -> Self {
        let mut r = Reader { buf: bytes, pos: 0 };
        let pelvis = get_pelvis(&mut r);
        let left_leg = get_leg(&mut r);
        let right_leg = get_leg(&mut r);
        let is_calibrated = r.b();
        let mut messages = [0i16; 4];
        messages.iter_mut().for_each(|m| *m = r.i16());
        debug_assert_eq!(r.pos, CASSIE_OUT_PACKED_LEN);
        Self { pelvis, left_leg, right_leg, is_calibrated, messages }
    }

    /// Decodes a packet, checking its length and values against [`OutLimits::default`].
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        Self::decode_with(bytes, &OutLimits::default())
    }

    /// Decodes a packet, checking its length and values against `limits`.
    pub fn decode_with(bytes: &[u8], limits: &OutLimits) -> Result<Self, DecodeError> {
        let arr: &[u8; CASSIE_OUT_PACKED_LEN] =
            bytes.try_into().map_err(|_| DecodeError::WrongLength { expected: CASSIE_OUT_PACKED_LEN, got: bytes.len() })?;
        let out = Self::decode_unchecked(arr);
        validate_out(&out, limits)?;
        Ok(out)
    }
}

impl CassieUserIn {
    /// Packs into Agility's 58-byte layout (spec §2.2), in place.
    pub fn encode_to(&self, out: &mut [u8; CASSIE_USER_IN_PACKED_LEN]) {
        let mut w = Writer { buf: out, pos: 0 };
        w.fs(&self.torque);
        self.telemetry.iter().for_each(|&t| w.i16(t));
        debug_assert_eq!(w.pos, CASSIE_USER_IN_PACKED_LEN);
    }

    /// Packs into a new array (on the stack; no heap).
    #[must_use = "Did you mean encode_to()?"]
    pub fn encode(&self) -> [u8; CASSIE_USER_IN_PACKED_LEN] {
        let mut out = [0u8; CASSIE_USER_IN_PACKED_LEN];
        self.encode_to(&mut out);
        out
    }

    /// Unpacks without any value check.
    pub fn decode_unchecked(bytes: &[u8; CASSIE_USER_IN_PACKED_LEN]) -> Self {
        let mut r = Reader { buf: bytes, pos: 0 };
        let torque = r.fs();
        let mut telemetry = [0i16; 9];
        telemetry.iter_mut().for_each(|t| *t = r.i16());
        Self { torque, telemetry }
    }

    /// Decodes a packet, checking its length and that every torque is finite.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let arr: &[u8; CASSIE_USER_IN_PACKED_LEN] =
            bytes.try_into().map_err(|_| DecodeError::WrongLength { expected: CASSIE_USER_IN_PACKED_LEN, got: bytes.len() })?;
        let u = Self::decode_unchecked(arr);
        validate_user_in(&u)?;
        Ok(u)
    }
}
