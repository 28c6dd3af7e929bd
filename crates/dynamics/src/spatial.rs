//! Spatial (6-D) algebra in the world-aligned frame anchored at the base origin.
//!
//! All spatial vectors of [`Data`](crate::Data) are expressed with world axes about the point that
//! coincides with the floating base's origin at the current instant (a fixed point in space). This
//! keeps the numbers independent of how far the robot has walked from the world origin.

use nalgebra::{Matrix3, Vector3};

/// A spatial motion vector (twist or acceleration): angular part `w` and linear part `v` of the
/// body-fixed point at the reference point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Angular component (rad/s or rad/s²), world axes.
    pub w: Vector3<f64>,
    /// Linear component at the reference point (m/s or m/s²), world axes.
    pub v: Vector3<f64>,
}

/// A spatial force vector: moment `n` about the reference point and force `f`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment about the reference point (N·m), world axes.
    pub n: Vector3<f64>,
    /// Force (N), world axes.
    pub f: Vector3<f64>,
}

/// A spatial inertia about the reference point: mass `m`, first moment `h = m·c` (c the centre of
/// mass relative to the reference point) and rotational inertia `i` about the reference point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inertia {
    /// Mass (kg).
    pub m: f64,
    /// First moment of mass m·c (kg·m).
    pub h: Vector3<f64>,
    /// Rotational inertia about the reference point (kg·m²), world axes.
    pub i: Matrix3<f64>,
}

impl Motion {
    /// The zero motion.
    pub const ZERO: Motion = Motion { w: Vector3::new(0.0, 0.0, 0.0), v: Vector3::new(0.0, 0.0, 0.0) };

    /// `self × m`, the spatial cross product of two motions (Featherstone's `crm`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion { w: self.w.cross(&m.w), v: self.w.cross(&m.v) + self.v.cross(&m.w) }
    }

    /// `self ×* f`, the spatial cross product of a motion with a force (Featherstone's `crf`).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force { n: self.w.cross(&f.n) + self.v.cross(&f.f), f: self.w.cross(&f.f) }
    }

    /// `self · f`, the power of a force on this motion.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }

    /// `self · s`: the same pairing, with a motion-like vector used as the force slot, for
    /// CRBA's `Sᵀ (I S)`.
    #[inline]
    pub fn scaled(&self, s: f64) -> Motion {
        Motion { w: self.w * s, v: self.v * s }
    }

    /// Velocity (or acceleration part) of the body-fixed point at `r` from the reference point:
    /// `v + w × r`.
    #[inline]
    pub fn point_velocity(&self, r: &Vector3<f64>) -> Vector3<f64> {
        self.v + self.w.cross(r)
    }
}

impl core::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion { w: self.w + o.w, v: self.v + o.v }
    }
}

impl core::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.n += o.n;
        self.f += o.f;
    }
}

impl core::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force { n: self.n + o.n, f: self.f + o.f }
    }
}

impl Force {
    /// The zero force.
    pub const ZERO: Force = Force { n: Vector3::new(0.0, 0.0, 0.0), f: Vector3::new(0.0, 0.0, 0.0) };
}

impl Inertia {
    /// The zero inertia.
    pub const ZERO: Inertia =
        Inertia { m: 0.0, h: Vector3::new(0.0, 0.0, 0.0), i: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) };

    /// The spatial inertia of a body of mass `m` whose centre of mass sits at `c` from the reference
    /// point, with rotational inertia `i_com` about the centre of mass (all world axes).
    #[inline]
    pub fn from_com(m: f64, c: &Vector3<f64>, i_com: &Matrix3<f64>) -> Inertia {
        let h = c * m;
        // Parallel axis theorem: I_O = I_c + m (|c|² 1 − c cᵀ).
        let c2 = c.norm_squared();
        let mut i = *i_com - (c * c.transpose()) * m;
        i[(0, 0)] += m * c2;
        i[(1, 1)] += m * c2;
        i[(2, 2)] += m * c2;
        Inertia { m, h, i }
    }

    /// Momentum `I·s` of a motion `s`: (I_O ω + h × v, m v − h × ω).
    #[inline]
    pub fn mul_motion(&self, s: &Motion) -> Force {
        Force { n: self.i * s.w + self.h.cross(&s.v), f: s.v * self.m - self.h.cross(&s.w) }
    }

    /// Adds another inertia about the same reference point.
    #[inline]
    pub fn add_assign(&mut self, o: &Inertia) {
        self.m += o.m;
        self.h += o.h;
        self.i += o.i;
    }
}

/// Skew-symmetric matrix `[a]×` with `[a]× b = a × b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}
