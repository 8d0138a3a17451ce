//! Deterministic, counter-based random numbers for seeded noise.
//!
//! Noise in a simulation must not depend on how often or in which order it is sampled (an adaptive
//! integrator evaluates the disturbance at trial times it later rejects). So every random number
//! here is a pure function of `(seed, counter, channel)`: a SplitMix64 hash of the three words,
//! turned into a uniform or (Box–Muller) Gaussian sample. Nothing allocates.

/// SplitMix64 finaliser: a bijective 64-bit mixing function (Steele, Lea & Flood 2014).
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of `(seed, counter, channel)` into 64 well-mixed bits.
#[inline]
pub fn hash3(seed: u64, counter: u64, channel: u64) -> u64 {
    let a = splitmix64(seed ^ 0xA076_1D64_78BD_642F);
    let b = splitmix64(a ^ counter);
    splitmix64(b ^ channel.wrapping_mul(0xE703_7ED1_A0B4_28DB))
}

/// Uniform sample in the open interval (0, 1) from 64 random bits (52 of them used).
#[inline]
pub fn unit_open(bits: u64) -> f64 {
    ((bits >> 12) as f64 + 0.5) * (1.0 / (1u64 << 52) as f64)
}

/// Standard normal sample N(0, 1), a pure function of `(seed, counter, channel)` (Box–Muller).
#[inline]
pub fn gaussian(seed: u64, counter: u64, channel: u64) -> f64 {
    let u1 = unit_open(hash3(seed, counter, 2 * channel));
    let u2 = unit_open(hash3(seed, counter, 2 * channel + 1));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_is_deterministic_and_standard() {
        assert_eq!(gaussian(7, 3, 1), gaussian(7, 3, 1));
        assert_ne!(gaussian(7, 3, 1), gaussian(8, 3, 1));
        assert_ne!(gaussian(7, 3, 1), gaussian(7, 4, 1));
        assert_ne!(gaussian(7, 3, 1), gaussian(7, 3, 2));
        let n = 200_000u64;
        let (mut s, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let g = gaussian(42, k, 0);
            s += g;
            s2 += g * g;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
    }

    #[test]
    fn unit_open_stays_inside() {
        assert!(unit_open(0) > 0.0);
        assert!(unit_open(u64::MAX) < 1.0);
    }
}
