//! Spatial (6-D) vectors in Plücker coordinates, all expressed in the world frame at the
//! world origin O (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2).
//!
//! * A motion vector `v = (ω, v_O)`: angular velocity and the velocity of the body-fixed
//!   point that instantaneously coincides with O. The velocity of a point `p` of the body is
//!   `v_O + ω × p`.
//! * A force vector `f = (n_O, f)`: moment about O and resultant force.
//! * Cross products: `v × m = (ω × m_ω, ω × m_O + v_O × m_ω)` (motion),
//!   `v ×* f = (ω × n + v_O × f, ω × f)` (force); `v ×* f = −(v×)ᵀ f`.
//! * A rigid-body inertia at O is `I = [[Ī_O, [h]×], [[h]×ᵀ, m·1]]` with `h = m c` (first
//!   moment) and `Ī_O = I_c + m [c]×[c]×ᵀ = I_c + m (|c|² 1 − c cᵀ)`; `I v = (Ī_O ω + h × v_O,
//!   m v_O − h × ω)`.
//!
//! Expressing everything in one fixed frame means no coordinate transforms are needed in the
//! recursions (Featherstone §4.x "world-coordinates" variants): composite inertias are plain
//! sums, and a joint's motion subspace is `S = (z, p × z)` for a revolute joint with world
//! axis `z` through the world point `p`. The price is that `S` and `I` depend on `q`, which is
//! why every algorithm starts with forward kinematics.
//!
//! The vectors are kept as two `Vector3`s rather than an `SVector<T, 6>` so that the
//! block structure (skew matrices, the `[[Ī, h×], [−h×, m]]` inertia) is exploited directly.

use nalgebra::{Matrix3, RealField, Vector3};

/// Spatial motion vector `(ω, v_O)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion<T: RealField + Copy> {
    pub ang: Vector3<T>,
    pub lin: Vector3<T>,
}

/// Spatial force vector `(n_O, f)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force<T: RealField + Copy> {
    pub ang: Vector3<T>,
    pub lin: Vector3<T>,
}

/// Rigid-body (or composite) spatial inertia about the world origin: mass `m`, first moment
/// `h = m c`, rotational inertia `ibar = Ī_O` about O.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia<T: RealField + Copy> {
    pub m: T,
    pub h: Vector3<T>,
    pub ibar: Matrix3<T>,
}

impl<T: RealField + Copy> Motion<T> {
    pub fn zero() -> Self {
        Motion {
            ang: Vector3::zeros(),
            lin: Vector3::zeros(),
        }
    }
    /// `self × m` (motion cross product), the rate of change of a motion vector `m` fixed in a
    /// body moving with `self`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion<T>) -> Motion<T> {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }
    /// `self ×* f` (force cross product).
    #[inline]
    pub fn cross_force(&self, f: &Force<T>) -> Force<T> {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }
    /// Scalar product with a force: power `ω·n + v_O·f`.
    #[inline]
    pub fn dot(&self, f: &Force<T>) -> T {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
    #[inline]
    pub fn scale(&self, s: T) -> Motion<T> {
        Motion {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }
    #[inline]
    pub fn add(&self, o: &Motion<T>) -> Motion<T> {
        Motion {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
    /// Velocity of the world point `p` moving with this twist: `v_O + ω × p`.
    #[inline]
    pub fn point_velocity(&self, p: &Vector3<T>) -> Vector3<T> {
        self.lin + self.ang.cross(p)
    }
}

impl<T: RealField + Copy> Force<T> {
    pub fn zero() -> Self {
        Force {
            ang: Vector3::zeros(),
            lin: Vector3::zeros(),
        }
    }
    #[inline]
    pub fn add(&self, o: &Force<T>) -> Force<T> {
        Force {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl<T: RealField + Copy> Inertia<T> {
    pub fn zero() -> Self {
        Inertia {
            m: T::zero(),
            h: Vector3::zeros(),
            ibar: Matrix3::zeros(),
        }
    }
    /// Inertia of a body of mass `m` with CoM at world point `c` and rotational inertia
    /// `icom` about the CoM (world axes): parallel-axis theorem to O.
    #[inline]
    pub fn from_com(m: T, c: &Vector3<T>, icom: &Matrix3<T>) -> Self {
        let h = c * m;
        let cc = c.norm_squared();
        let mut ibar = icom - h * c.transpose();
        for k in 0..3 {
            ibar[(k, k)] += m * cc;
        }
        Inertia { m, h, ibar }
    }
    /// `I v`: spatial momentum of a body with this inertia moving with `v`.
    #[inline]
    pub fn mul(&self, v: &Motion<T>) -> Force<T> {
        Force {
            ang: self.ibar * v.ang + self.h.cross(&v.lin),
            lin: v.lin * self.m - self.h.cross(&v.ang),
        }
    }
    #[inline]
    pub fn add_assign(&mut self, o: &Inertia<T>) {
        self.m += o.m;
        self.h += o.h;
        self.ibar += o.ibar;
    }
}
