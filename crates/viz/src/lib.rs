#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod encoder;
mod error;
mod live;
mod scene;
mod tf;

pub use encoder::{ROBOT_DESCRIPTION_TOPIC, SCENE_PERIOD_NS, SCENE_TOPIC, TF_TOPIC, TickEncoder};
pub use error::VizError;
pub use live::{LiveSettings, LiveStats, LiveTap};
pub use scene::FORCE_SCALE;
pub use tf::LinkTree;
