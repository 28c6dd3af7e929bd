//! The immutable robot model: a floating-base kinematic tree built once from a URDF.

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::error::ModelBuildError;

/// How a body moves relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// The floating base: 7 configuration and 6 velocity coordinates in MuJoCo's free-joint
    /// convention, q = [position (world), quaternion (w, x, y, z)], v = [linear velocity (world),
    /// angular velocity (body frame)].
    Free,
    /// Rotation about a unit axis fixed in the joint frame (rad).
    Revolute {
        /// Unit axis in the joint (= child body) frame.
        axis: Vector3<f64>,
    },
    /// Translation along a unit axis fixed in the joint frame (m).
    Prismatic {
        /// Unit axis in the joint (= child body) frame.
        axis: Vector3<f64>,
    },
}

impl JointKind {
    /// Number of configuration coordinates.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::Free => 7,
            _ => 1,
        }
    }
    /// Number of velocity coordinates.
    pub fn nv(&self) -> usize {
        match self {
            JointKind::Free => 6,
            _ => 1,
        }
    }
}

/// A moving body: one URDF link plus every link welded to it by fixed joints.
#[derive(Debug, Clone)]
pub struct Body {
    /// Name of the URDF link that carries the body frame.
    pub name: String,
    /// Name of the joint that moves this body (`"floating_base"` for the root).
    pub joint_name: String,
    /// Index of the parent body; `None` for the root.
    pub parent: Option<usize>,
    /// The joint's kind and axis.
    pub joint: JointKind,
    /// Rotation of the joint frame at zero joint angle, in the parent body's frame.
    pub placement_rotation: Matrix3<f64>,
    /// Origin of the joint frame in the parent body's frame (m).
    pub placement_translation: Vector3<f64>,
    /// Mass of the body and its welded links (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body axes (kg·m²).
    pub inertia: Matrix3<f64>,
    /// First configuration index of the joint in q.
    pub idx_q: usize,
    /// First velocity index of the joint in v.
    pub idx_v: usize,
    /// Bodies from the root to this one, inclusive (root first).
    pub support: Vec<usize>,
}

/// A named frame rigidly attached to a body: every URDF link has one, and operational points
/// (contact points, sensor sites) may be added.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Name (the URDF link name for link frames).
    pub name: String,
    /// The body it is attached to.
    pub body: usize,
    /// Its rotation in the body frame.
    pub rotation: Matrix3<f64>,
    /// Its origin in the body frame (m).
    pub translation: Vector3<f64>,
}

/// A distance constraint ‖p_a − p_b‖ = length between two body-fixed points (Cassie's achilles rod).
#[derive(Debug, Clone)]
pub struct DistanceConstraint {
    /// Name of the constraint.
    pub name: String,
    /// Body carrying point A.
    pub body_a: usize,
    /// Point A in body A's frame (m).
    pub point_a: Vector3<f64>,
    /// Body carrying point B.
    pub body_b: usize,
    /// Point B in body B's frame (m).
    pub point_b: Vector3<f64>,
    /// Rod length (m).
    pub length: f64,
}

/// Per-degree-of-freedom properties that URDF cannot hold (or holds only partly).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointProperties {
    /// Reflected rotor inertia added to the mass matrix diagonal (kg·m²).
    pub armature: f64,
    /// Viscous damping (N·m·s/rad).
    pub damping: f64,
    /// Spring stiffness (N·m/rad), about `spring_reference`.
    pub stiffness: f64,
    /// Rest angle of the spring (rad).
    pub spring_reference: f64,
}

/// The robot model. Built once (`Model::from_urdf`), immutable in the control loop; all scratch
/// memory lives in [`Data`](crate::Data).
#[derive(Debug, Clone)]
pub struct Model {
    /// Robot name.
    pub name: String,
    /// Configuration dimension.
    pub nq: usize,
    /// Velocity dimension.
    pub nv: usize,
    /// Bodies in depth-first order; body 0 is the floating base.
    pub bodies: Vec<Body>,
    /// Frames: one per URDF link (same index order as the URDF's depth-first traversal), then any
    /// added operational frames.
    pub frames: Vec<Frame>,
    /// Names of the non-root joints in velocity order (v[6 + k] belongs to `joint_names[k]`).
    pub joint_names: Vec<String>,
    /// Per velocity coordinate properties (dim nv); the base's are zero.
    pub dof: Vec<JointProperties>,
    /// Lower position limit per non-root joint (rad or m), `-inf` if none.
    pub lower_limit: Vec<f64>,
    /// Upper position limit per non-root joint, `+inf` if none.
    pub upper_limit: Vec<f64>,
    /// Effort limit per non-root joint (N·m or N), as written in the URDF.
    pub effort_limit: Vec<f64>,
    /// Velocity limit per non-root joint (rad/s or m/s), as written in the URDF.
    pub velocity_limit: Vec<f64>,
    /// Distance constraints (loop closures).
    pub distance_constraints: Vec<DistanceConstraint>,
    /// Gravity acceleration in world (m/s²).
    pub gravity: Vector3<f64>,
}

fn rpy_matrix(rpy: &[f64; 3]) -> Matrix3<f64> {
    // URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

fn finite3(a: &[f64; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

struct LinkInertial {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

fn link_inertial(link: &urdf_rs::Link) -> Result<LinkInertial, ModelBuildError> {
    let inl = &link.inertial;
    let m = inl.mass.value;
    if !m.is_finite() || m < 0.0 {
        return Err(ModelBuildError::InvalidMass { link: link.name.clone(), mass: m });
    }
    let it = &inl.inertia;
    let vals = [it.ixx, it.ixy, it.ixz, it.iyy, it.iyz, it.izz];
    if !vals.iter().all(|x| x.is_finite()) {
        return Err(ModelBuildError::NonFinite { owner: "link", name: link.name.clone(), field: "inertia" });
    }
    if !finite3(&inl.origin.xyz.0) || !finite3(&inl.origin.rpy.0) {
        return Err(ModelBuildError::NonFinite { owner: "link", name: link.name.clone(), field: "inertial origin" });
    }
    let i_frame = Matrix3::new(it.ixx, it.ixy, it.ixz, it.ixy, it.iyy, it.iyz, it.ixz, it.iyz, it.izz);
    let r = rpy_matrix(&inl.origin.rpy.0);
    let inertia = r * i_frame * r.transpose();
    check_inertia(&link.name, &inertia)?;
    Ok(LinkInertial { mass: m, com: Vector3::from(inl.origin.xyz.0), inertia })
}

fn check_inertia(link: &str, i: &Matrix3<f64>) -> Result<(), ModelBuildError> {
    let scale = i.abs().max().max(1e-300);
    let eig = i.symmetric_eigenvalues();
    let tol = 1e-9 * scale;
    let bad =
        eig.iter().any(|&e| e < -tol) || eig[0] + eig[1] < eig[2] - tol || eig[1] + eig[2] < eig[0] - tol || eig[0] + eig[2] < eig[1] - tol;
    if bad { Err(ModelBuildError::InvalidInertia { link: link.to_string() }) } else { Ok(()) }
}

/// Combines a welded link's inertial (given in the body frame through `rot`, `pos`) into a body.
fn merge_inertia(body: &mut Body, add: &LinkInertial, rot: &Matrix3<f64>, pos: &Vector3<f64>) {
    let m_new = body.mass + add.mass;
    if m_new <= 0.0 {
        return;
    }
    let c_add = pos + rot * add.com;
    let c_new = (body.com * body.mass + c_add * add.mass) / m_new;
    let shift = |c: &Vector3<f64>, m: f64| {
        let d = c - c_new;
        (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
    };
    body.inertia = body.inertia + shift(&body.com, body.mass) + rot * add.inertia * rot.transpose() + shift(&c_add, add.mass);
    body.com = c_new;
    body.mass = m_new;
}

impl Model {
    /// Builds a floating-base model from a parsed URDF. The URDF's root link becomes the floating
    /// base (free joint, named `floating_base`); links welded by fixed joints merge into their
    /// parent body and keep a [`Frame`]. Bodies and velocity coordinates are numbered depth-first,
    /// children in the order their joints appear in the file (MuJoCo's order for the same tree).
    pub fn from_urdf(robot: &urdf_rs::Robot) -> Result<Model, ModelBuildError> {
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (k, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), k).is_some() {
                return Err(ModelBuildError::DuplicateName { kind: "link", name: l.name.clone() });
            }
        }
        let mut joint_names_seen: HashMap<&str, ()> = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (j, joint) in robot.joints.iter().enumerate() {
            if joint_names_seen.insert(joint.name.as_str(), ()).is_some() {
                return Err(ModelBuildError::DuplicateName { kind: "joint", name: joint.name.clone() });
            }
            let p = *link_index.get(joint.parent.link.as_str()).ok_or_else(|| ModelBuildError::MissingLink {
                joint: joint.name.clone(),
                role: "parent",
                link: joint.parent.link.clone(),
            })?;
            let c = *link_index.get(joint.child.link.as_str()).ok_or_else(|| ModelBuildError::MissingLink {
                joint: joint.name.clone(),
                role: "child",
                link: joint.child.link.clone(),
            })?;
            if let Some(first) = parent_joint[c] {
                return Err(ModelBuildError::MultipleParents {
                    link: joint.child.link.clone(),
                    first: robot.joints[first].name.clone(),
                    second: joint.name.clone(),
                });
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
        }
        let roots: Vec<usize> = (0..robot.links.len()).filter(|&k| parent_joint[k].is_none()).collect();
        if roots.len() != 1 {
            if roots.is_empty() {
                // Every link has a parent: the graph must contain a cycle.
                return Err(ModelBuildError::Cycle { link: robot.links.first().map(|l| l.name.clone()).unwrap_or_default() });
            }
            let names = roots.iter().map(|&k| robot.links[k].name.as_str()).collect::<Vec<_>>().join(", ");
            return Err(ModelBuildError::Root { count: roots.len(), names });
        }
        let root = roots[0];

        let root_inertial = link_inertial(&robot.links[root])?;
        let mut model = Model {
            name: robot.name.clone(),
            nq: 7,
            nv: 6,
            bodies: vec![Body {
                name: robot.links[root].name.clone(),
                joint_name: "floating_base".to_string(),
                parent: None,
                joint: JointKind::Free,
                placement_rotation: Matrix3::identity(),
                placement_translation: Vector3::zeros(),
                mass: root_inertial.mass,
                com: root_inertial.com,
                inertia: root_inertial.inertia,
                idx_q: 0,
                idx_v: 0,
                support: vec![0],
            }],
            frames: vec![Frame {
                name: robot.links[root].name.clone(),
                body: 0,
                rotation: Matrix3::identity(),
                translation: Vector3::zeros(),
            }],
            joint_names: Vec::new(),
            dof: vec![JointProperties::default(); 6],
            lower_limit: Vec::new(),
            upper_limit: Vec::new(),
            effort_limit: Vec::new(),
            velocity_limit: Vec::new(),
            distance_constraints: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
        };

        // Depth-first traversal; the stack holds (joint index, parent frame index).
        let mut visited = vec![false; robot.links.len()];
        visited[root] = true;
        let mut stack: Vec<(usize, usize)> = children[root].iter().rev().map(|&j| (j, 0)).collect();
        while let Some((j, parent_frame)) = stack.pop() {
            let joint = &robot.joints[j];
            let child = link_index[joint.child.link.as_str()];
            if visited[child] {
                return Err(ModelBuildError::Cycle { link: joint.child.link.clone() });
            }
            visited[child] = true;
            let frame_idx = model.add_link_joint(robot, joint, &robot.links[child], parent_frame)?;
            for &cj in children[child].iter().rev() {
                stack.push((cj, frame_idx));
            }
        }
        if let Some(k) = visited.iter().position(|v| !v) {
            return Err(ModelBuildError::Cycle { link: robot.links[k].name.clone() });
        }
        Ok(model)
    }

    /// Adds the child link of `joint` under the frame `parent_frame`; returns the new frame index.
    fn add_link_joint(
        &mut self,
        _robot: &urdf_rs::Robot,
        joint: &urdf_rs::Joint,
        link: &urdf_rs::Link,
        parent_frame: usize,
    ) -> Result<usize, ModelBuildError> {
        if !finite3(&joint.origin.xyz.0) || !finite3(&joint.origin.rpy.0) {
            return Err(ModelBuildError::NonFinite { owner: "joint", name: joint.name.clone(), field: "origin" });
        }
        let inertial = link_inertial(link)?;
        let pf = &self.frames[parent_frame];
        let parent_body = pf.body;
        // Joint frame expressed in the parent body's frame.
        let rot = pf.rotation * rpy_matrix(&joint.origin.rpy.0);
        let pos = pf.translation + pf.rotation * Vector3::from(joint.origin.xyz.0);
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic => {
                let a = joint.axis.xyz.0;
                let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                if !n.is_finite() || n < 1e-12 {
                    return Err(ModelBuildError::ZeroAxis { joint: joint.name.clone(), axis: a });
                }
                let axis = Vector3::from(a) / n;
                Some(if joint.joint_type == urdf_rs::JointType::Prismatic {
                    JointKind::Prismatic { axis }
                } else {
                    JointKind::Revolute { axis }
                })
            }
            ref other => {
                return Err(ModelBuildError::UnsupportedJoint { joint: joint.name.clone(), kind: format!("{other:?}").to_lowercase() });
            }
        };
        match kind {
            None => {
                merge_inertia(&mut self.bodies[parent_body], &inertial, &rot, &pos);
                self.frames.push(Frame { name: link.name.clone(), body: parent_body, rotation: rot, translation: pos });
            }
            Some(kind) => {
                let lim = &joint.limit;
                let vals = [lim.effort, lim.velocity];
                if vals.iter().any(|x| x.is_nan()) || lim.lower.is_nan() || lim.upper.is_nan() {
                    return Err(ModelBuildError::NonFinite { owner: "joint", name: joint.name.clone(), field: "limit" });
                }
                let damping = joint.dynamics.as_ref().map_or(0.0, |d| d.damping);
                if !damping.is_finite() || damping < 0.0 {
                    return Err(ModelBuildError::InvalidValue {
                        what: format!("damping of joint `{}`", joint.name),
                        reason: format!("{damping}"),
                    });
                }
                let body_idx = self.bodies.len();
                let mut support = self.bodies[parent_body].support.clone();
                support.push(body_idx);
                self.bodies.push(Body {
                    name: link.name.clone(),
                    joint_name: joint.name.clone(),
                    parent: Some(parent_body),
                    joint: kind,
                    placement_rotation: rot,
                    placement_translation: pos,
                    mass: inertial.mass,
                    com: inertial.com,
                    inertia: inertial.inertia,
                    idx_q: self.nq,
                    idx_v: self.nv,
                    support,
                });
                self.nq += 1;
                self.nv += 1;
                self.joint_names.push(joint.name.clone());
                let (lo, hi) = if joint.joint_type == urdf_rs::JointType::Continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (lim.lower, lim.upper)
                };
                self.lower_limit.push(lo);
                self.upper_limit.push(hi);
                self.effort_limit.push(lim.effort);
                self.velocity_limit.push(lim.velocity);
                self.dof.push(JointProperties { damping, ..Default::default() });
                self.frames.push(Frame {
                    name: link.name.clone(),
                    body: body_idx,
                    rotation: Matrix3::identity(),
                    translation: Vector3::zeros(),
                });
            }
        }
        Ok(self.frames.len() - 1)
    }

    /// Parses URDF text and builds the model.
    pub fn from_urdf_str(text: &str) -> Result<Model, ModelBuildError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelBuildError::Parse(e.to_string()))?;
        Model::from_urdf(&robot)
    }

    /// Total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Index of the body named `name` (a URDF link that is not welded to another).
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Index of the frame named `name`.
    pub fn frame_index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Velocity index of the joint named `name` (the same index for `v` and, shifted by one, `q`).
    pub fn joint_velocity_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().find(|b| b.joint_name == name).map(|b| b.idx_v)
    }

    /// Configuration index of the joint named `name`.
    pub fn joint_config_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().find(|b| b.joint_name == name).map(|b| b.idx_q)
    }

    /// Sets armature, damping and spring of a joint (model construction time only).
    pub fn set_joint_properties(&mut self, joint: &str, props: JointProperties) -> Result<(), ModelBuildError> {
        let iv = self
            .joint_velocity_index(joint)
            .filter(|&i| i >= 6)
            .ok_or_else(|| ModelBuildError::UnknownName { kind: "joint", name: joint.to_string() })?;
        for (what, x) in [("armature", props.armature), ("damping", props.damping), ("stiffness", props.stiffness)] {
            if !x.is_finite() || x < 0.0 {
                return Err(ModelBuildError::InvalidValue {
                    what: format!("{what} of joint `{joint}`"),
                    reason: format!("{x} is not a finite non-negative number"),
                });
            }
        }
        if !props.spring_reference.is_finite() {
            return Err(ModelBuildError::InvalidValue {
                what: format!("spring reference of joint `{joint}`"),
                reason: "not finite".into(),
            });
        }
        self.dof[iv] = props;
        Ok(())
    }

    /// Adds an operational frame (a contact point, a sensor site) rigidly attached to an existing
    /// frame; returns its index.
    pub fn add_frame(
        &mut self,
        name: &str,
        parent_frame: &str,
        translation: Vector3<f64>,
        rotation: Matrix3<f64>,
    ) -> Result<usize, ModelBuildError> {
        if self.frame_index(name).is_some() {
            return Err(ModelBuildError::DuplicateName { kind: "frame", name: name.to_string() });
        }
        let pf =
            self.frame_index(parent_frame).ok_or_else(|| ModelBuildError::UnknownName { kind: "frame", name: parent_frame.to_string() })?;
        let p = &self.frames[pf];
        let frame = Frame {
            name: name.to_string(),
            body: p.body,
            rotation: p.rotation * rotation,
            translation: p.translation + p.rotation * translation,
        };
        self.frames.push(frame);
        Ok(self.frames.len() - 1)
    }

    /// Adds a distance constraint between points given in two link frames; returns its index.
    pub fn add_distance_constraint(
        &mut self,
        name: &str,
        frame_a: &str,
        point_a: Vector3<f64>,
        frame_b: &str,
        point_b: Vector3<f64>,
        length: f64,
    ) -> Result<usize, ModelBuildError> {
        if !(length.is_finite() && length > 0.0) {
            return Err(ModelBuildError::InvalidValue { what: format!("length of constraint `{name}`"), reason: format!("{length}") });
        }
        let fa = self.frame_index(frame_a).ok_or_else(|| ModelBuildError::UnknownName { kind: "frame", name: frame_a.to_string() })?;
        let fb = self.frame_index(frame_b).ok_or_else(|| ModelBuildError::UnknownName { kind: "frame", name: frame_b.to_string() })?;
        let (a, b) = (&self.frames[fa], &self.frames[fb]);
        let c = DistanceConstraint {
            name: name.to_string(),
            body_a: a.body,
            point_a: a.translation + a.rotation * point_a,
            body_b: b.body,
            point_b: b.translation + b.rotation * point_b,
            length,
        };
        self.distance_constraints.push(c);
        Ok(self.distance_constraints.len() - 1)
    }

    /// The neutral configuration: base at the origin with identity orientation, joints at zero.
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        q[3] = 1.0;
        q
    }
}

impl TryFrom<&urdf_rs::Robot> for Model {
    type Error = ModelBuildError;
    fn try_from(robot: &urdf_rs::Robot) -> Result<Model, ModelBuildError> {
        Model::from_urdf(robot)
    }
}
