//! Small 3-D helpers shared by the algorithms.
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Spatial inertia of a rigid body about a frame's origin, in that frame's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialInertia {
    /// Mass m.
    pub mass: f64,
    /// First moment of mass h = m c (c: centre of mass).
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the frame origin (not about the centre of mass).
    pub rotational: Matrix3<f64>,
}

impl SpatialInertia {
    /// The zero inertia (a massless body).
    pub fn zero() -> Self {
        SpatialInertia {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            rotational: Matrix3::zeros(),
        }
    }

    /// Centre of mass (the origin for a massless body).
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vector3::zeros()
        }
    }
}

/// The rigid transform with rotation `r` (assumed orthonormal) and translation `t`.
pub(crate) fn isometry(r: &Matrix3<f64>, t: &Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(*t),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r)),
    )
}

/// `[a×]`: the cross-product matrix of `a`.
#[inline(always)]
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `a × e_z` = (a_y, −a_x, 0).
#[inline(always)]
pub(crate) fn cross_ez(a: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.y, -a.x, 0.0)
}

/// A spatial motion vector (angular part, linear part): a body velocity, a joint's spatial axis
/// S or its rate Ṡ. In the base frame the linear part is taken at the base origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Motion {
    pub(crate) ang: Vector3<f64>,
    pub(crate) lin: Vector3<f64>,
}

impl Motion {
    pub(crate) fn zero() -> Self {
        Motion {
            ang: Vector3::zeros(),
            lin: Vector3::zeros(),
        }
    }

    /// The spatial cross product `self × m` = (ω × m_ang, ω × m_lin + v × m_ang).
    #[inline(always)]
    pub(crate) fn cross(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// `selfᵀ f`: the power of the force `f` along this motion (for an axis S, the joint's share
    /// of `f`).
    #[inline(always)]
    pub(crate) fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
}

/// A spatial force vector (moment, force); in the base frame the moment is about the base origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Force {
    pub(crate) ang: Vector3<f64>,
    pub(crate) lin: Vector3<f64>,
}

impl Force {
    pub(crate) fn zero() -> Self {
        Force {
            ang: Vector3::zeros(),
            lin: Vector3::zeros(),
        }
    }
}

impl SpatialInertia {
    /// `I m` = (Ī ω + h × v, m v − h × ω) for a motion m = (ω, v) about the same origin.
    #[inline(always)]
    pub(crate) fn times(&self, m: &Motion) -> Force {
        Force {
            ang: self.rotational * m.ang + self.first_moment.cross(&m.lin),
            lin: m.lin * self.mass - self.first_moment.cross(&m.ang),
        }
    }

    /// `self += other` (both about the same origin, in the same axes).
    #[inline(always)]
    pub(crate) fn add(&mut self, other: &SpatialInertia) {
        self.mass += other.mass;
        self.first_moment += other.first_moment;
        self.rotational += other.rotational;
    }
}

/// `(sin x, cos x)`, within a few ulps of libm, several times faster than glibc's `sincos` for
/// the joint angles seen here. Cody–Waite reduction by π/2 (three 33-bit parts of π/2, exact for
/// |x| < 1e5) and the fdlibm/musl kernels on [−π/4, π/4]; larger or non-finite x goes to libm.
// The constants are fdlibm's decimal literals, which parse to the intended doubles.
#[allow(clippy::excessive_precision)]
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // The abs() < 1e5 test is false for NaN and ±inf as well.
    if x.abs() >= 1e5 || x.is_nan() {
        return x.sin_cos();
    }
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00; // first 33 bits of π/2
    const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11; // next 33 bits
    const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21; // next 33 bits
                                                          // Round to nearest with the 1.5·2⁵² trick (exact for |x·2/π| < 2⁵¹; `f64::round` is a libm
                                                          // call on baseline x86-64).
    const ROUNDER: f64 = 6_755_399_441_055_744.0;
    let k = (x * FRAC_2_PI + ROUNDER) - ROUNDER;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (s, c) = kernel_sin_cos(r);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// musl's `__sin` and `__cos` kernels (from fdlibm) for |r| ≤ π/4, without the tail term.
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn kernel_sin_cos(r: f64) -> (f64, f64) {
    const S1: f64 = -1.666_666_666_666_663_243_48e-01;
    const S2: f64 = 8.333_333_333_322_489_461_24e-03;
    const S3: f64 = -1.984_126_982_985_794_931_34e-04;
    const S4: f64 = 2.755_731_370_707_006_767_89e-06;
    const S5: f64 = -2.505_076_025_340_686_341_95e-08;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-02;
    const C2: f64 = -1.388_888_888_887_410_957_49e-03;
    const C3: f64 = 2.480_158_728_947_672_941_78e-05;
    const C4: f64 = -2.755_731_435_139_066_330_35e-07;
    const C5: f64 = 2.087_572_321_298_174_827_90e-09;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = r * r;
    let w = z * z;
    let ps = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let s = r + z * r * (S1 + z * ps);
    let pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus_hz = 1.0 - hz;
    let c = one_minus_hz + (((1.0 - one_minus_hz) - hz) + z * pc);
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::sin_cos;

    /// Within 2e-16 (about one ulp at 1) of libm.
    fn check(x: f64) {
        let (s, c) = sin_cos(x);
        let (s0, c0) = x.sin_cos();
        assert!((c - c0).abs() <= 2e-16, "cos({x:e}): {c:e} vs {c0:e}");
        assert!((s - s0).abs() <= 2e-16, "sin({x:e}): {s:e} vs {s0:e}");
    }

    #[test]
    fn matches_libm() {
        let mut x = -1e5 + 0.123;
        while x < 1e5 {
            check(x);
            x += 0.917;
        }
        let mut x = -7.0;
        while x < 7.0 {
            check(x);
            x += 1.3e-4;
        }
        for k in -64..=64 {
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(m + d);
            }
        }
        for x in [0.0, -0.0, 1e-300, 1e5, -1e5, 1e10, 3e300] {
            check(x);
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }
}
