//! Byte-exact checks against the spec's test vectors and offsets (§2, §6), and round trips.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic
mod common;
use cassie_io::*;
use common::*;
use proptest::prelude::*;

fn first_diff(a: &[u8], b: &[u8]) -> Option<usize> {
    a.iter().zip(b).position(|(x, y)| x != y)
}

#[test]
fn vector_a_packs_byte_exact() {
    let bytes = vector_a_struct().encode();
    let want = hex(VECTOR_A);
    assert_eq!(want.len(), CASSIE_USER_IN_PACKED_LEN);
    assert_eq!(bytes.as_slice(), want.as_slice(), "first diff at {:?}", first_diff(&bytes, &want));
    let back = CassieUserIn::decode(&want).unwrap();
    assert_eq!(back.telemetry, vector_a_struct().telemetry);
    for (b, a) in back.torque.iter().zip(vector_a_struct().torque) {
        assert_eq!(*b, f64::from(a as f32));
    }
}

#[test]
fn vector_b_packs_byte_exact() {
    let bytes = vector_b_struct().encode();
    let want = hex(VECTOR_B);
    assert_eq!(want.len(), CASSIE_OUT_PACKED_LEN);
    assert_eq!(bytes.as_slice(), want.as_slice(), "first diff at {:?}", first_diff(&bytes, &want));
}

#[test]
fn vector_b_spot_checks_and_decode() {
    let b = hex(VECTOR_B);
    assert_eq!(&b[4..8], &[0x08, 0, 0, 0]);
    assert_eq!(&b[108..112], &hex("17b75139")[..]);
    assert_eq!(&b[302..306], &hex("c3f51c41")[..]);
    assert_eq!(&b[306..310], &hex("0000803f")[..]);
    assert_eq!(&b[332..334], &hex("3706")[..]);
    assert_eq!(&b[424..428], &hex("c58f99bf")[..]);
    assert_eq!(b[688], 1);
    assert_eq!(&b[689..691], &hex("7b02")[..]);
    // Vector B itself fails validation only because the right foot joint reads 0 (out of its
    // range): the spec sets only the left one.
    let err = CassieOut::decode(&b).unwrap_err();
    assert_eq!(
        err,
        DecodeError::OutOfRange {
            field: Field { name: "rightLeg.footJoint.position", index: None },
            value: 0.0,
            min: -140f64.to_radians() - 0.2,
            max: -30f64.to_radians() + 0.2
        }
    );
    let o = CassieOut::decode_unchecked(b.as_slice().try_into().unwrap());
    assert_eq!(o.left_leg.knee_drive.position, -1.1996999979019165);
    assert_eq!(o.pelvis.target_pc.task_execution_time, 0.00019999999494757503);
    assert_eq!(o.messages, [635, 0, 0, 0]);
    assert_eq!(o.pelvis.vector_nav.vpe_status, 0x1234);
    assert!(o.calibrated());
}

/// One field at a time with the marker 1.1f (cdcc8c3f) at the spec's offsets (§2.1).
#[test]
fn float_offsets_match_the_spec_table() {
    type Set = fn(&mut CassieOut);
    let cases: &[(usize, Set)] = &[
        (108, |o| o.pelvis.target_pc.task_execution_time = 1.1),
        (116, |o| o.pelvis.target_pc.cpu_temperature = 1.1),
        (121, |o| o.pelvis.battery.state_of_charge = 1.1),
        (125, |o| o.pelvis.battery.voltage[0] = 1.1),
        (125 + 11 * 4, |o| o.pelvis.battery.voltage[11] = 1.1),
        (173, |o| o.pelvis.battery.current = 1.1),
        (177, |o| o.pelvis.battery.temperature[0] = 1.1),
        (195, |o| o.pelvis.radio.channel[0] = 1.1),
        (195 + 8 * 4, |o| o.pelvis.radio.channel[8] = 1.1),
        (262, |o| o.pelvis.vector_nav.pressure = 1.1),
        (266, |o| o.pelvis.vector_nav.temperature = 1.1),
        (270, |o| o.pelvis.vector_nav.magnetic_field[0] = 1.1),
        (282, |o| o.pelvis.vector_nav.angular_velocity[0] = 1.1),
        (294, |o| o.pelvis.vector_nav.linear_acceleration[0] = 1.1),
        (306, |o| o.pelvis.vector_nav.orientation[0] = 1.1),
        (318, |o| o.pelvis.vector_nav.orientation[3] = 1.1),
        (328, |o| o.pelvis.vtm_temperature = 1.1),
        (332 + 2, |o| o.left_leg.hip_roll_drive.position = 1.1),
        (332 + 30 + 6, |o| o.left_leg.hip_yaw_drive.velocity = 1.1),
        (424, |o| o.left_leg.knee_drive.position = 1.1),
        (332 + 120 + 26, |o| o.left_leg.foot_drive.gear_ratio = 1.1),
        (332 + 150, |o| o.left_leg.shin_joint.position = 1.1),
        (332 + 162, |o| o.left_leg.tarsus_joint.velocity = 1.1),
        (332 + 170, |o| o.left_leg.foot_joint.velocity = 1.1),
        (640, |o| o.right_leg.foot_drive.torque = 1.1),
        (510 + 60 + 22, |o| o.right_leg.hip_pitch_drive.torque_limit = 1.1),
        (510 + 166, |o| o.right_leg.foot_joint.position = 1.1),
    ];
    let zero = CassieOut::default().encode();
    for &(off, set) in cases {
        let mut o = CassieOut::default();
        set(&mut o);
        let b = o.encode();
        let changed: Vec<usize> = (0..b.len()).filter(|&i| b[i] != zero[i]).collect();
        assert_eq!(&b[off..off + 4], &[0xcd, 0xcc, 0x8c, 0x3f], "offset {off}");
        assert!(changed.iter().all(|&i| (off..off + 4).contains(&i)), "offset {off}: {changed:?}");
    }
}

#[test]
fn integer_and_bool_offsets_match_the_spec_table() {
    type Set = fn(&mut CassieOut);
    let cases: &[(usize, &[u8], Set)] = &[
        (0, &[0xff, 0xff, 0xff, 0x7f], |o| o.pelvis.target_pc.ether_cat_status[0] = i32::MAX),
        (24 + 20 * 4, &[1, 2, 3, 4], |o| o.pelvis.target_pc.ether_cat_notifications[20] = 0x0403_0201),
        (112, &[3, 0, 0, 0], |o| o.pelvis.target_pc.overload_counter = 3),
        (120, &[1], |o| o.pelvis.battery.data_good = 1),
        (193, &[1], |o| o.pelvis.radio.radio_receiver_signal_good = 1),
        (194, &[1], |o| o.pelvis.radio.receiver_medulla_signal_good = 1),
        (259, &[1], |o| o.pelvis.vector_nav.data_good = 1),
        (260, &[0x34, 0x12], |o| o.pelvis.vector_nav.vpe_status = 0x1234),
        (322, &[7], |o| o.pelvis.medulla_counter = 7),
        (323, &[0x9f, 0], |o| o.pelvis.medulla_cpu_load = 159),
        (325, &[1], |o| o.pelvis.bleeder_state = 1),
        (326, &[1], |o| o.pelvis.left_reed_switch_state = 1),
        (327, &[1], |o| o.pelvis.right_reed_switch_state = 1),
        (332, &[0x37, 0x06], |o| o.left_leg.hip_roll_drive.status_word = 0x0637),
        (332 + 174, &[9], |o| o.left_leg.medulla_counter = 9),
        (332 + 175, &[0x5e, 0], |o| o.left_leg.medulla_cpu_load = 94),
        (332 + 177, &[1], |o| o.left_leg.reed_switch_state = 1),
        (510 + 120, &[0x37, 0x06], |o| o.right_leg.foot_drive.status_word = 0x0637),
        (510 + 177, &[1], |o| o.right_leg.reed_switch_state = 1),
        (688, &[1], |o| o.is_calibrated = 1),
        (689 + 6, &[0x7b, 0x02], |o| o.messages[3] = 635),
    ];
    for &(off, want, set) in cases {
        let mut o = CassieOut::default();
        set(&mut o);
        let b = o.encode();
        assert_eq!(&b[off..off + want.len()], want, "offset {off}");
        assert_eq!(b.iter().filter(|&&x| x != 0).count(), want.iter().filter(|&&x| x != 0).count(), "offset {off}");
        assert_eq!(CassieOut::decode_unchecked(&b), o);
    }
}

#[test]
fn a_bool_byte_other_than_0_or_1_is_rejected_and_lengths_are_checked() {
    let mut b = hex(VECTOR_B);
    b[688] = 0x80;
    // Kept raw by the unchecked decode (a u8, so no undefined behaviour), never read as true...
    let raw = CassieOut::decode_unchecked(b.as_slice().try_into().unwrap());
    assert_eq!((raw.is_calibrated, raw.calibrated()), (0x80, false));
    // ...and rejected by the checked one, naming the field and the byte.
    let e = CassieOut::decode(&b).unwrap_err();
    assert_eq!(e, DecodeError::BadFlag { field: Field { name: "isCalibrated", index: None }, value: 0x80 });
    assert_eq!(e.to_string(), "isCalibrated is a bool but holds the byte 0x80 (only 0 or 1 are valid)");
    for n in [0, 1, 696, 698, 699] {
        let v = vec![0u8; n];
        assert_eq!(CassieOut::decode(&v), Err(DecodeError::WrongLength { expected: 697, got: n }));
    }
    assert_eq!(CassieUserIn::decode(&[0; 60]), Err(DecodeError::WrongLength { expected: 58, got: 60 }));
}

#[test]
fn struct_round_trips_exactly_for_f32_values() {
    let o = sample_out();
    assert_eq!(CassieOut::decode(&o.encode()), Ok(o));
    let u = CassieUserIn::decode_unchecked(&vector_a_struct().encode());
    assert_eq!(CassieUserIn::decode(&u.encode()), Ok(u));
}

#[test]
fn nan_and_overflow_follow_the_c_cast() {
    let mut u = CassieUserIn::default();
    u.torque[0] = f64::NAN;
    u.torque[1] = 1e300;
    u.torque[2] = -1e300;
    let back = CassieUserIn::decode_unchecked(&u.encode());
    assert!(back.torque[0].is_nan());
    assert_eq!(back.torque[1], f64::INFINITY);
    assert_eq!(back.torque[2], f64::NEG_INFINITY);
    let err = CassieUserIn::decode(&u.encode()).unwrap_err();
    assert!(matches!(err, DecodeError::NonFinite { field: Field { name: "torque", index: Some(0) }, .. }), "{err}");
    assert_eq!(err.to_string(), "torque[0] is not finite (NaN)");
}

const BOOL_OFFSETS: [usize; 10] = [120, 193, 194, 259, 325, 326, 327, 509, 687, 688];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    /// bytes → struct → bytes is the identity (bool bytes are kept raw: validation judges them)
    /// except for the quiet bit of signalling NaNs (x86 sets it when widening f32 → f64).
    #[test]
    fn bytes_round_trip(b in proptest::collection::vec(any::<u8>(), 697)) {
        let arr: [u8; 697] = b.clone().try_into().unwrap();
        let b2 = CassieOut::decode_unchecked(&arr).encode();
        for i in 0..697 {
            if BOOL_OFFSETS.contains(&i) {
                prop_assert_eq!(b2[i], b[i]);
            } else if b2[i] != b[i] {
                prop_assert_eq!(b2[i] ^ b[i], 0x40, "byte {}", i);
            }
        }
        prop_assert_eq!(CassieOut::decode_unchecked(&b2).encode(), b2);
    }

    #[test]
    fn user_in_round_trip(t in proptest::array::uniform10(-300.0f32..300.0), tel in proptest::array::uniform9(any::<i16>())) {
        let u = CassieUserIn { torque: t.map(f64::from), telemetry: tel };
        prop_assert_eq!(CassieUserIn::decode(&u.encode()), Ok(u));
    }
}

/// Spec §6 C: `process_packet_header` from a zeroed state.
#[test]
fn header_vector_c() {
    let mut s = HeaderState::new();
    let steps = [((5, 0), (1, 5), 1, 5), ((6, 1), (2, 6), 1, 1), ((8, 2), (3, 8), 1, 2), ((9, 2), (4, 9), 2, 1)];
    for ((seq, ack), (o0, o1), delay, diff) in steps {
        let info = s.on_receive(PacketHeader { seq, ack });
        assert_eq!(s.next_out(), PacketHeader { seq: o0, ack: o1 });
        assert_eq!((info.delay, info.diff), (delay, diff), "in [{seq},{ack}]");
    }
    // Wrap: seq_out = last_in = 255, in [0, 254] → out [0, 0], delay 2, diff 1.
    let mut s = HeaderState::new();
    s.on_receive(PacketHeader { seq: 255, ack: 0 });
    for _ in 0..255 {
        s.next_out(); // the first answers (seq_out stays 1); 254 unanswered ones advance it to 255
    }
    let info = s.on_receive(PacketHeader { seq: 0, ack: 254 });
    assert_eq!(s.next_out(), PacketHeader { seq: 0, ack: 0 });
    assert_eq!((info.delay, info.diff, info.status), (2, 1, SeqStatus::InOrder));
}

#[test]
fn header_status_classification() {
    let mut s = HeaderState::new();
    assert_eq!(s.on_receive(PacketHeader { seq: 10, ack: 0 }).status, SeqStatus::First);
    assert_eq!(s.on_receive(PacketHeader { seq: 11, ack: 0 }).status, SeqStatus::InOrder);
    assert_eq!(s.on_receive(PacketHeader { seq: 11, ack: 0 }).status, SeqStatus::Repeated);
    assert_eq!(s.on_receive(PacketHeader { seq: 14, ack: 0 }).status, SeqStatus::Gap { lost: 2 });
    assert_eq!(s.on_receive(PacketHeader { seq: 12, ack: 0 }).status, SeqStatus::Stale);
    assert!(SeqStatus::Stale.is_bad() && SeqStatus::Repeated.is_bad() && !SeqStatus::InOrder.is_bad());
}
