//! [`TickEncoder`]: the tick record as the JSON tick channel plus Foxglove's 3D channels.

use controller::TickRecord;
use dynamics::{Cassie, Data, forward_kinematics};
use foxglove::Encode;
use foxglove::messages::{FrameTransforms, SceneUpdate};
use mcap_log::{AttachmentSpec, ChannelSpec, Emit, Encoder, JsonEncoder, LogError, string_message};

use crate::tf::{LinkTree, stamp};
use crate::{VizError, scene};

/// Topic of the link transforms (`foxglove.FrameTransforms`).
pub const TF_TOPIC: &str = "/tf";
/// Topic of the plan and contact forces (`foxglove.SceneUpdate`).
pub const SCENE_TOPIC: &str = "/controller/scene";
/// Topic of the URDF (`std_msgs/String`, JSON), written once.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";

/// The scene is written at most this often (ns of log time; 100 Hz): the plan changes slowly, and
/// a scene every 1 kHz tick doubled the log (1.7 kB a message).
pub const SCENE_PERIOD_NS: u64 = 10_000_000;

/// Channel indices, in [`Encoder::channels`] order.
const TICK: usize = 0;
const TF: usize = 1;
const SCENE: usize = 2;
const DESCRIPTION: usize = 3;

/// Encodes each [`TickRecord`] as `/controller/tick` (JSON) and `/tf` (protobuf, Foxglove's
/// schema), every [`SCENE_PERIOD_NS`] as `/controller/scene` too, and `/robot_description` once;
/// attaches `cassie.urdf`.
/// Kinematics: the shipped model (the controller's own), from the record's q.
pub struct TickEncoder {
    json: JsonEncoder,
    cassie: Cassie,
    data: Data,
    tree: LinkTree,
    urdf: &'static str,
    described: bool,
    last_scene: Option<u64>,
    buf: Vec<u8>,
}

impl TickEncoder {
    /// The encoder for the shipped model (`models/cassie/cassie.urdf`, compiled in).
    ///
    /// # Errors
    /// [`VizError::Model`] / [`VizError::UnknownLink`] if the model and its URDF disagree.
    pub fn new() -> Result<Self, VizError> {
        let cassie = Cassie::shipped().map_err(|e| VizError::Model(e.to_string()))?;
        let urdf = dynamics::cassie::SHIPPED_URDF;
        let tree = LinkTree::new(urdf, &cassie.model)?;
        let data = Data::new(&cassie.model);
        Ok(Self {
            json: JsonEncoder::new(),
            cassie,
            data,
            tree,
            urdf,
            described: false,
            last_scene: None,
            buf: Vec::with_capacity(16 * 1024),
        })
    }

    /// The URDF link names (the `/tf` child frames).
    pub fn link_names(&self) -> Vec<String> {
        self.tree.names().map(str::to_string).collect()
    }
}

fn protobuf_spec<T: Encode>(topic: &str) -> ChannelSpec {
    let schema = T::get_schema();
    ChannelSpec {
        topic: topic.into(),
        schema_name: schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
        schema_encoding: schema.as_ref().map(|s| s.encoding.clone()).unwrap_or_default(),
        schema: schema.map(|s| s.data.into_owned()).unwrap_or_default(),
        message_encoding: T::get_message_encoding(),
        latched: false,
    }
}

impl Encoder<TickRecord> for TickEncoder {
    fn channels(&self) -> Vec<ChannelSpec> {
        vec![
            ChannelSpec::of_record::<TickRecord>(),
            protobuf_spec::<FrameTransforms>(TF_TOPIC),
            protobuf_spec::<SceneUpdate>(SCENE_TOPIC),
            ChannelSpec {
                topic: ROBOT_DESCRIPTION_TOPIC.into(),
                schema_name: "std_msgs/String".into(),
                schema_encoding: "jsonschema".into(),
                schema: br#"{"type":"object","properties":{"data":{"type":"string","description":"URDF (XML)"}}}"#.to_vec(),
                message_encoding: "json".into(),
                latched: true,
            },
        ]
    }

    fn attachments(&self) -> Vec<AttachmentSpec> {
        vec![AttachmentSpec { name: "cassie.urdf".into(), media_type: "application/xml".into(), data: self.urdf.as_bytes().to_vec() }]
    }

    fn encode(&mut self, r: &TickRecord, log_time: u64, emit: &mut Emit<'_>) -> Result<(), LogError> {
        if !self.described {
            self.buf.clear();
            string_message(self.urdf, &mut self.buf);
            emit(DESCRIPTION, &self.buf)?;
            self.described = true;
        }
        self.json.encode(r, log_time, &mut |_, data| emit(TICK, data))?;
        // A bad q (NaN from a faulty packet) gives no 3D messages for this tick.
        if forward_kinematics(&self.cassie.model, &mut self.data, &r.q).is_err() {
            return Ok(());
        }
        let t = stamp(log_time);
        if let Some(tf) = self.tree.transforms(&self.cassie.model, &self.data, t) {
            self.buf.clear();
            if tf.encode(&mut self.buf).is_ok() {
                emit(TF, &self.buf)?;
            }
            if self.last_scene.is_none_or(|t0| log_time < t0 || log_time - t0 >= SCENE_PERIOD_NS) {
                self.last_scene = Some(log_time);
                self.buf.clear();
                if scene::scene(r, &self.cassie, &self.data, t).encode(&mut self.buf).is_ok() {
                    emit(SCENE, &self.buf)?;
                }
            }
        }
        Ok(())
    }
}
