//! Every URDF link's pose as Foxglove frame transforms, parent link → link, from `dynamics`.

use dynamics::{Data, Model, frame_placement};
use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

use crate::VizError;

/// The root's parent frame in the transforms (the world, z up, as the model's q).
pub const WORLD_FRAME: &str = "world";

/// One link: its frame in the model and its parent link's (None: the root, parent `world`).
#[derive(Clone, Debug)]
struct Link {
    name: String,
    frame: usize,
    parent: Option<usize>,
}

/// The URDF's link tree mapped onto the kinematic model's frames.
#[derive(Clone, Debug)]
pub struct LinkTree {
    links: Vec<Link>,
    /// Parent link name of each link (`world` for the root), in `links` order.
    parents: Vec<String>,
}

impl LinkTree {
    /// Parses `urdf` (the model's own URDF) and finds each link's frame in `model`.
    ///
    /// # Errors
    /// [`VizError::Model`] if the URDF does not parse, [`VizError::UnknownLink`] if a link is
    /// not a frame of `model`.
    pub fn new(urdf: &str, model: &Model) -> Result<Self, VizError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| VizError::Model(e.to_string()))?;
        let frame = |name: &str| model.frame_index(name).ok_or_else(|| VizError::UnknownLink(name.to_string()));
        let mut links = Vec::with_capacity(robot.links.len());
        let mut parents = Vec::with_capacity(robot.links.len());
        for l in &robot.links {
            let parent = robot.joints.iter().find(|j| j.child.link == l.name).map(|j| j.parent.link.clone());
            links.push(Link { name: l.name.clone(), frame: frame(&l.name)?, parent: None });
            parents.push(parent.unwrap_or_else(|| WORLD_FRAME.to_string()));
        }
        for k in 0..links.len() {
            if parents[k] != WORLD_FRAME {
                let p = links.iter().position(|l| l.name == parents[k]).ok_or_else(|| VizError::UnknownLink(parents[k].clone()))?;
                links[k].parent = Some(p);
            }
        }
        Ok(Self { links, parents })
    }

    /// The link names (the transforms' child frames), in URDF order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.links.iter().map(|l| l.name.as_str())
    }

    /// Number of links.
    pub fn len(&self) -> usize {
        self.links.len()
    }

    /// Whether there is no link.
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// One transform per link at `stamp`, from `data` after `dynamics::forward_kinematics`;
    /// None if a placement is not finite (the record's q was bad).
    pub fn transforms(&self, model: &Model, data: &Data, stamp: Timestamp) -> Option<FrameTransforms> {
        let mut world = Vec::with_capacity(self.links.len());
        for l in &self.links {
            let (r, p) = frame_placement(model, data, l.frame).ok()?;
            if !(r.iter().all(|x| x.is_finite()) && p.iter().all(|x| x.is_finite())) {
                return None;
            }
            world.push((r, p));
        }
        let transforms = self
            .links
            .iter()
            .zip(&self.parents)
            .zip(&world)
            .map(|((l, parent), (r, p))| {
                let (rel_r, rel_p) = match l.parent {
                    None => (*r, *p),
                    Some(k) => {
                        let (rp, pp) = &world[k];
                        (rp.transpose() * r, rp.transpose() * (p - pp))
                    }
                };
                FrameTransform {
                    timestamp: Some(stamp),
                    parent_frame_id: parent.clone(),
                    child_frame_id: l.name.clone(),
                    translation: Some(Vector3 { x: rel_p.x, y: rel_p.y, z: rel_p.z }),
                    rotation: Some(quaternion(&rel_r)),
                }
            })
            .collect();
        Some(FrameTransforms { transforms })
    }
}

/// A rotation matrix as Foxglove's quaternion (x, y, z, w).
pub(crate) fn quaternion(r: &Matrix3<f64>) -> Quaternion {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

/// Log time (ns) as a Foxglove timestamp.
pub(crate) fn stamp(t_ns: u64) -> Timestamp {
    Timestamp::new((t_ns / 1_000_000_000) as u32, (t_ns % 1_000_000_000) as u32)
}
