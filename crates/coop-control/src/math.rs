//! Small numerical helpers: signed fractional powers `a^[γ] = |a|^γ sign(a)`, angle wrapping and the
//! SO(3) exponential / logarithm with the left Jacobian (for the spatial tangent-space error).

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// `sign(a)` with `sign(0) = 0` (the convention of the sliding-mode literature).
#[inline]
pub fn sign(a: f64) -> f64 {
    // Branchless, so loops over the d components vectorise.
    ((a > 0.0) as i8 - (a < 0.0) as i8) as f64
}

/// A precomputed exponent γ with fast paths for the exponents the paper uses (0.5, 0.75, 0.25):
/// `|a|^γ` by square roots instead of `powf`, which keeps one control step in the 100 ns range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Power {
    gamma: f64,
    kind: PowerKind,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum PowerKind {
    Half,
    Quarter,
    ThreeQuarters,
    One,
    General,
}

impl Power {
    /// Prepares `|a|^gamma`.
    pub fn new(gamma: f64) -> Self {
        let kind = if gamma == 0.5 {
            PowerKind::Half
        } else if gamma == 0.25 {
            PowerKind::Quarter
        } else if gamma == 0.75 {
            PowerKind::ThreeQuarters
        } else if gamma == 1.0 {
            PowerKind::One
        } else {
            PowerKind::General
        };
        Self { gamma, kind }
    }

    /// The exponent.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// `|a|^γ` for `a ≥ 0` (the caller passes `|a|`).
    #[inline]
    pub fn abs_pow(&self, a: f64) -> f64 {
        match self.kind {
            PowerKind::Half => a.sqrt(),
            PowerKind::Quarter => a.sqrt().sqrt(),
            PowerKind::ThreeQuarters => {
                let r = a.sqrt();
                r * r.sqrt()
            }
            PowerKind::One => a,
            PowerKind::General => a.powf(self.gamma),
        }
    }

    /// The signed power `a^[γ] = |a|^γ sign(a)`.
    #[inline]
    pub fn sig(&self, a: f64) -> f64 {
        // |a|^γ is 0 at a = 0, so copysign gives sign(a)|a|^γ without a branch.
        self.abs_pow(a.abs()).copysign(a)
    }
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -std::f64::consts::PI && a <= std::f64::consts::PI {
        return a;
    }
    let two_pi = std::f64::consts::TAU;
    let mut w = a.rem_euclid(two_pi); // [0, 2π)
    if w > std::f64::consts::PI {
        w -= two_pi;
    }
    w
}

/// The skew matrix `[w]×` with `[w]× v = w × v`.
#[inline]
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// SO(3) logarithm of a unit quaternion as a rotation vector with angle in [0, π].
/// Uses `2 atan2(|v|, |w|)`, accurate near the identity and near π.
pub fn log_quat(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let qq: &Quaternion<f64> = q.as_ref();
    let (w, v) = if qq.w < 0.0 {
        (-qq.w, -qq.imag())
    } else {
        (qq.w, qq.imag())
    };
    let n = v.norm();
    if n < 1e-300 {
        return Vector3::zeros();
    }
    let angle = 2.0 * n.atan2(w);
    // angle/sin(angle/2) = angle/n, stable for small n via the series 2(1 + n²/6) when w ≈ 1.
    let scale = if n < 1e-8 { 2.0 / w } else { angle / n };
    v * scale
}

/// SO(3) exponential of a rotation vector, as a unit quaternion.
pub fn exp_quat(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*phi)
}

/// The left Jacobian `J_l(φ)` of SO(3): `ω = J_l(φ) φ̇` for `R = Exp(φ)`, ω in world axes.
pub fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = phi.norm_squared();
    let th = th2.sqrt();
    let (a, b) = if th < 1e-4 {
        (0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0)
    } else {
        ((1.0 - th.cos()) / th2, (th - th.sin()) / (th2 * th))
    };
    let k = hat(phi);
    Matrix3::identity() + k * a + k * k * b
}

/// Coefficient `c(θ) = 1/θ² − cot(θ/2)/(2θ)` of `J_l⁻¹ = I − ½[φ]× + c [φ]×²` and its derivative `c'(θ)`.
fn jl_inv_coeff(th: f64) -> (f64, f64) {
    if th < 0.05 {
        let t2 = th * th;
        (
            1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0,
            th / 360.0 + t2 * th / 7560.0,
        )
    } else {
        let half = 0.5 * th;
        let cot = half.cos() / half.sin();
        let csc2 = 1.0 / (half.sin() * half.sin());
        let c = 1.0 / (th * th) - cot / (2.0 * th);
        let dc = -2.0 / (th * th * th) + cot / (2.0 * th * th) + csc2 / (4.0 * th);
        (c, dc)
    }
}

/// The inverse left Jacobian `J_l⁻¹(φ)` (finite for |φ| < 2π; singular at |φ| = 2π).
pub fn left_jacobian_inv(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (c, _) = jl_inv_coeff(phi.norm());
    let k = hat(phi);
    Matrix3::identity() - k * 0.5 + k * k * c
}

/// `J_l(φ)`, `J_l⁻¹(φ)` and the coefficients `c(θ)`, `c'(θ)` of `J_l⁻¹ = I − ½[φ]× + c [φ]×²`,
/// from a single `sin_cos` of θ/2 (the per-step hot path of the spatial error).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct So3Jacobians {
    /// J_l(φ).
    pub jl: Matrix3<f64>,
    /// J_l⁻¹(φ).
    pub jl_inv: Matrix3<f64>,
    /// c(θ).
    pub c: f64,
    /// c'(θ).
    pub dc: f64,
}

impl So3Jacobians {
    /// Evaluates at φ (|φ| < 2π).
    pub fn new(phi: &Vector3<f64>) -> Self {
        let th2 = phi.norm_squared();
        let th = th2.sqrt();
        let (a, b, c, dc) = if th < 0.05 {
            let t4 = th2 * th2;
            (
                0.5 - th2 / 24.0 + t4 / 720.0,
                1.0 / 6.0 - th2 / 120.0 + t4 / 5040.0,
                1.0 / 12.0 + th2 / 720.0 + t4 / 30240.0,
                th / 360.0 + th2 * th / 7560.0,
            )
        } else {
            let (sh, ch) = (0.5 * th).sin_cos();
            let sin = 2.0 * sh * ch;
            let one_m_cos = 2.0 * sh * sh;
            let cot = ch / sh;
            let csc2 = 1.0 / (sh * sh);
            (
                one_m_cos / th2,
                (th - sin) / (th2 * th),
                1.0 / th2 - cot / (2.0 * th),
                -2.0 / (th2 * th) + cot / (2.0 * th2) + csc2 / (4.0 * th),
            )
        };
        let k = hat(phi);
        // [φ]×² = φ φᵀ − θ² I.
        let k2 = phi * phi.transpose() - Matrix3::identity() * th2;
        Self {
            jl: Matrix3::identity() + k * a + k2 * b,
            jl_inv: Matrix3::identity() - k * 0.5 + k2 * c,
            c,
            dc,
        }
    }

    /// `(d/dt J_l⁻¹(φ)) w` for the given `φ̇`.
    pub fn jl_inv_dot_times(
        &self,
        phi: &Vector3<f64>,
        phi_dot: &Vector3<f64>,
        w: &Vector3<f64>,
    ) -> Vector3<f64> {
        let th = phi.norm();
        let th_dot = if th > 0.0 { phi.dot(phi_dot) / th } else { 0.0 };
        let pw = phi.cross(w);
        -0.5 * phi_dot.cross(w)
            + phi.cross(&pw) * (self.dc * th_dot)
            + (phi_dot.cross(&pw) + phi.cross(&phi_dot.cross(w))) * self.c
    }
}

/// `(d/dt J_l⁻¹(φ)) w` for a given `φ̇`, without forming the matrix derivative.
pub fn left_jacobian_inv_dot_times(
    phi: &Vector3<f64>,
    phi_dot: &Vector3<f64>,
    w: &Vector3<f64>,
) -> Vector3<f64> {
    let th = phi.norm();
    let (c, dc) = jl_inv_coeff(th);
    let th_dot = if th > 0.0 { phi.dot(phi_dot) / th } else { 0.0 };
    let pw = phi.cross(w);
    -0.5 * phi_dot.cross(w)
        + phi.cross(&pw) * (dc * th_dot)
        + (phi_dot.cross(&pw) + phi.cross(&phi_dot.cross(w))) * c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powers_match_powf() {
        for &g in &[0.25, 0.5, 0.75, 0.6, 0.8, 1.0] {
            let p = Power::new(g);
            for &a in &[0.0f64, 1e-9, 0.3, 1.0, 7.5, 1e6] {
                let want = a.powf(g);
                assert!(
                    (p.abs_pow(a) - want).abs() <= 1e-14 * want.max(1.0),
                    "{g} {a}"
                );
                assert_eq!(p.sig(-a), -p.sig(a));
            }
        }
    }

    #[test]
    fn wrap() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn jl_inverse_and_series_agree() {
        for &th in &[0.0, 1e-6, 0.01, 0.049, 0.051, 0.5, 2.0, 3.0, 3.1] {
            let phi = Vector3::new(0.3, -0.5, 0.81).normalize() * th;
            let p = left_jacobian(&phi) * left_jacobian_inv(&phi);
            assert!((p - Matrix3::identity()).norm() < 1e-10, "theta {th}: {p}");
        }
        // Series and closed form of c(θ) meet continuously at the switch.
        let (a, da) = jl_inv_coeff(0.0499999);
        let (b, db) = jl_inv_coeff(0.0500001);
        assert!((a - b).abs() < 1e-9 && (da - db).abs() < 1e-7);
        // The combined evaluation agrees with the separate functions on both sides of the switch.
        for &th in &[0.0, 0.03, 0.07, 1.0, 3.1] {
            let phi = Vector3::new(0.6, -0.0, 0.8) * th;
            let j = So3Jacobians::new(&phi);
            assert!((j.jl - left_jacobian(&phi)).norm() < 1e-12, "{th}");
            assert!((j.jl_inv - left_jacobian_inv(&phi)).norm() < 1e-12, "{th}");
            let (pd, w) = (Vector3::new(0.1, 0.2, -0.3), Vector3::new(-1.0, 0.5, 0.2));
            let d = j.jl_inv_dot_times(&phi, &pd, &w) - left_jacobian_inv_dot_times(&phi, &pd, &w);
            assert!(d.norm() < 1e-12, "{th}");
        }
    }

    #[test]
    fn log_exp_round_trip_near_pi() {
        for &th in &[1e-12, 1e-5, 1.0, 3.0, std::f64::consts::PI - 1e-5] {
            let phi = Vector3::new(-0.2, 0.9, 0.4).normalize() * th;
            let back = log_quat(&exp_quat(&phi));
            assert!((back - phi).norm() < 1e-10, "{th}");
        }
    }
}
