//! The 3D channels read back from an MCAP file: schemas, encodings, one transform message per
//! tick, frames = the URDF's links, transforms that compose to `dynamics`' placements, scene
//! entities for the swing feet and the stance feet's forces, the URDF attachment.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod common;

use std::collections::{BTreeMap, BTreeSet};

use dynamics::{Cassie, Data, forward_kinematics, frame_placement};
use foxglove::messages::{FrameTransforms, SceneUpdate};
use mcap_log::{Logger, LoggerSettings};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use prost::Message as _;
use viz::{FORCE_SCALE, TickEncoder};

struct Read {
    channels: BTreeMap<String, (String, String, String)>, // topic → (schema name, schema encoding, message encoding)
    messages: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
    attachments: Vec<(String, String, Vec<u8>)>,
}

fn read(path: &std::path::Path) -> Read {
    let bytes = std::fs::read(path).expect("read log");
    let mut out = Read { channels: BTreeMap::new(), messages: BTreeMap::new(), attachments: Vec::new() };
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        let schema = m.channel.schema.as_ref().expect("schema");
        out.channels.insert(m.channel.topic.clone(), (schema.name.clone(), schema.encoding.clone(), m.channel.message_encoding.clone()));
        out.messages.entry(m.channel.topic.clone()).or_default().push((m.log_time, m.data.into_owned()));
    }
    let summary = mcap::Summary::read(&bytes).expect("summary").expect("indexed file");
    for a in &summary.attachment_indexes {
        let at = mcap::read::attachment(&bytes, a).expect("attachment");
        out.attachments.push((at.name, at.media_type, at.data.into_owned()));
    }
    out
}

fn log(n: usize, name: &str) -> (Read, Vec<controller::TickRecord>) {
    let records = common::records(n);
    let path = std::env::temp_dir().join(format!("viz-{name}-{}.mcap", std::process::id()));
    let logger = Logger::with_encoder(Some(&path), LoggerSettings::default(), None, TickEncoder::new().expect("encoder")).expect("log");
    for (k, r) in records.iter().enumerate() {
        assert!(logger.log(k as u64 * 1_000_000, r));
    }
    let stats = logger.finish().expect("finish");
    assert_eq!((stats.written, stats.dropped), (n as u64, 0));
    let out = read(&path);
    std::fs::remove_file(&path).ok();
    (out, records)
}

#[test]
fn channels_schemas_and_encodings() {
    let (r, _) = log(20, "schemas");
    let want = [
        ("/controller/tick", ("cassie.ControllerTick", "jsonschema", "json")),
        ("/tf", ("foxglove.FrameTransforms", "protobuf", "protobuf")),
        ("/controller/scene", ("foxglove.SceneUpdate", "protobuf", "protobuf")),
        ("/robot_description", ("std_msgs/String", "jsonschema", "json")),
    ];
    assert_eq!(r.channels.len(), want.len(), "{:?}", r.channels.keys());
    for (topic, (name, senc, menc)) in want {
        assert_eq!(r.channels[topic], (name.to_string(), senc.to_string(), menc.to_string()), "{topic}");
    }
    // One transform message per tick, at the tick's log time; a scene every 10 ms; the URDF once.
    let ticks: Vec<u64> = r.messages["/controller/tick"].iter().map(|m| m.0).collect();
    assert_eq!(ticks.len(), 20);
    assert_eq!(r.messages["/tf"].iter().map(|m| m.0).collect::<Vec<_>>(), ticks);
    let scenes: Vec<u64> = r.messages["/controller/scene"].iter().map(|m| m.0).collect();
    assert_eq!(scenes, [0, viz::SCENE_PERIOD_NS]); // ticks at 0..19 ms
    let desc = &r.messages["/robot_description"];
    assert_eq!(desc.len(), 1);
    let json: serde_json::Value = serde_json::from_slice(&desc[0].1).expect("json");
    assert_eq!(json["data"].as_str(), Some(dynamics::cassie::SHIPPED_URDF));
    // The URDF is attached too.
    assert_eq!(r.attachments.len(), 1);
    assert_eq!((r.attachments[0].0.as_str(), r.attachments[0].1.as_str()), ("cassie.urdf", "application/xml"));
    assert_eq!(r.attachments[0].2, dynamics::cassie::SHIPPED_URDF.as_bytes());
}

#[test]
fn transforms_are_the_links_and_compose_to_the_kinematics() {
    let (r, records) = log(30, "tf");
    let cassie = Cassie::shipped().expect("model");
    let robot = urdf_links();
    let mut data = Data::new(&cassie.model);
    for ((_, bytes), rec) in r.messages["/tf"].iter().zip(&records) {
        let tf = FrameTransforms::decode(bytes.as_slice()).expect("decode");
        let children: BTreeSet<String> = tf.transforms.iter().map(|t| t.child_frame_id.clone()).collect();
        assert_eq!(children, robot, "child frames must be exactly the URDF's links");
        assert_eq!(tf.transforms.len(), robot.len(), "one transform per link");
        // Compose parent → child transforms from `world` and compare with the model's placements.
        let by_child: BTreeMap<&str, _> = tf.transforms.iter().map(|t| (t.child_frame_id.as_str(), t)).collect();
        forward_kinematics(&cassie.model, &mut data, &rec.q).expect("fk");
        for link in &robot {
            let (mut rot, mut pos) = (Matrix3::identity(), Vector3::zeros());
            let mut frame = link.as_str();
            while frame != "world" {
                let t = by_child[frame];
                let tr = t.translation.as_ref().expect("translation");
                let q = t.rotation.as_ref().expect("rotation");
                let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)).to_rotation_matrix().into_inner();
                // world ← frame = (world ← parent) · (parent ← frame), built from the leaf up.
                pos = r * pos + Vector3::new(tr.x, tr.y, tr.z);
                rot = r * rot;
                frame = t.parent_frame_id.as_str();
            }
            let f = cassie.model.frame_index(link).expect("frame");
            let (r_want, p_want) = frame_placement(&cassie.model, &data, f).expect("placement");
            assert!((pos - p_want).norm() < 1e-9, "{link}: {pos:?} vs {p_want:?}");
            assert!((rot - r_want).norm() < 1e-9, "{link}");
        }
    }
}

#[test]
fn scene_has_swing_feet_and_stance_forces() {
    let (r, records) = log(400, "scene");
    let (mut arrows, mut lines) = (0, 0);
    let scenes = &r.messages["/controller/scene"];
    assert_eq!(scenes.len(), 40);
    for (t, bytes) in scenes {
        let rec = &records[(*t / 1_000_000) as usize];
        let s = SceneUpdate::decode(bytes.as_slice()).expect("decode");
        let ids: Vec<&str> = s.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["swing_left", "swing_right", "contacts"]);
        assert!(s.entities.iter().all(|e| e.frame_id == "world"));
        let contacts = &s.entities[2];
        // One arrow per contact point whose QP force is at least 1 N, FORCE_SCALE m per N.
        let forces: Vec<f64> = rec.contact_forces.chunks(3).map(|f| Vector3::new(f[0], f[1], f[2]).norm()).filter(|n| *n >= 1.0).collect();
        assert_eq!(contacts.arrows.len(), forces.len());
        for (a, n) in contacts.arrows.iter().zip(&forces) {
            assert!((a.shaft_length + a.head_length - n * FORCE_SCALE).abs() < 1e-9);
        }
        arrows += contacts.arrows.len();
        // A swing line exactly when the record's spline covers this tick.
        for (k, e) in s.entities[..2].iter().enumerate() {
            let active = rec.swing[k].is_some_and(|sw| rec.t >= sw.times()[0] && rec.t <= sw.times()[2]);
            assert_eq!(e.lines.len(), usize::from(active), "side {k} at t = {}", rec.t);
            lines += e.lines.len();
            if active {
                // The line runs from the liftoff knot to the target (the footstep), in world.
                let pts = &e.lines[0].points;
                let sw = rec.swing[k].expect("active");
                let (pelvis, ryaw) = (Vector3::new(rec.q[0], rec.q[1], rec.q[2]), yaw_rotation(&rec.q[3..7]));
                let end = pelvis + ryaw * sw.knots()[2];
                let last = pts.last().expect("points");
                assert!((Vector3::new(last.x, last.y, last.z) - end).norm() < 1e-9);
            }
        }
    }
    assert!(arrows > 0, "standing on both feet, the QP pushes on the floor");
    assert!(lines > 0, "a swing spline is drawn");
}

fn yaw_rotation(q: &[f64]) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).into_inner()
}

fn urdf_links() -> BTreeSet<String> {
    let robot = urdf_rs::read_from_string(dynamics::cassie::SHIPPED_URDF).expect("urdf");
    robot.links.iter().map(|l| l.name.clone()).collect()
}
