//! The per-event random stream and the few distributions the toy draws from.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Exp1, StandardNormal};

/// splitmix64 finaliser: a bijective mixer, so distinct inputs give distinct seeds.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A random stream owned by one event; it depends only on (seed, process, event number), so
/// an event comes out the same whichever batch or thread generates it. Uniform variates are
/// computed here from xoshiro256++ words; normal and exponential ones are `rand_distr`'s
/// ziggurats (pinned by Cargo.lock).
pub struct EventRng(Xoshiro256PlusPlus);

impl EventRng {
    /// The stream of event `event` of process `process_index` under `seed`.
    pub fn new(seed: u64, process_index: i32, event: u64) -> Self {
        let h = splitmix64(splitmix64(seed) ^ process_index as u64);
        let h = splitmix64(h ^ splitmix64(event));
        EventRng(Xoshiro256PlusPlus::seed_from_u64(h))
    }

    /// Uniform in [0, 1): the top 53 bits of the next word (written out rather than taken
    /// from `rand`, so the stream cannot change with its releases).
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// True with probability p.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Uniform integer in 0..=max, by Lemire's multiply-shift (bias below 2^-32 · max, far
    /// under anything measurable here).
    pub fn integer_to(&mut self, max: u32) -> u32 {
        (((self.0.next_u64() >> 32) * (u64::from(max) + 1)) >> 32) as u32
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }

    /// Standard exponential (mean 1).
    pub fn exp1(&mut self) -> f64 {
        Exp1.sample(&mut self.0)
    }

    /// An azimuth uniform in [-pi, pi).
    pub fn phi(&mut self) -> f64 {
        self.uniform_in(-std::f64::consts::PI, std::f64::consts::PI)
    }

    /// A direction uniform on the unit sphere.
    pub fn isotropic(&mut self) -> [f64; 3] {
        let cos_theta = self.uniform_in(-1.0, 1.0);
        let phi = self.phi();
        crate::kinematics::unit_vector(cos_theta, phi)
    }

    /// Gamma(k, theta) for integer shape k: a sum of k exponentials.
    pub fn gamma_int(&mut self, k: u32, theta: f64) -> f64 {
        theta * (0..k).map(|_| self.exp1()).sum::<f64>()
    }

    /// Beta(a, b) for integer a, b, as Ga / (Ga + Gb).
    pub fn beta_int(&mut self, a: u32, b: u32) -> f64 {
        let ga = self.gamma_int(a, 1.0);
        let gb = self.gamma_int(b, 1.0);
        ga / (ga + gb)
    }

    /// Poisson with the given mean: Knuth's product of uniforms below 30, a rounded normal
    /// above (the multiplicities here never need the far tail exact). Non-positive or
    /// non-finite means give 0.
    pub fn poisson(&mut self, mean: f64) -> u32 {
        if mean <= 0.0 || !mean.is_finite() {
            return 0;
        }
        if mean < 30.0 {
            let limit = (-mean).exp();
            let mut k = 0;
            let mut prod = self.uniform();
            while prod > limit {
                k += 1;
                prod *= self.uniform();
            }
            k
        } else {
            (mean + mean.sqrt() * self.normal()).round().max(0.0) as u32
        }
    }

    /// A Breit-Wigner (Cauchy) mass around `m` of width `gamma`, truncated to
    /// |x - m| < cut * gamma, by inverting its CDF over the truncated range.
    pub fn breit_wigner(&mut self, m: f64, gamma: f64, cut: f64) -> f64 {
        let half = 0.5 * gamma;
        let a = (cut * gamma / half).atan();
        m + half * self.uniform_in(-a, a).tan()
    }

    /// Log-uniform on [lo, hi] (dN/dx ~ 1/x); returns lo when hi <= lo.
    pub fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        if hi <= lo {
            return lo;
        }
        lo * (hi / lo).powf(self.uniform())
    }

    /// A power law dN/dx ~ x^-n above x_min (n > 1), by inverting its CDF.
    pub fn power_law(&mut self, x_min: f64, n: f64) -> f64 {
        // 1 - u is in (0, 1], so the power stays finite.
        x_min * (1.0 - self.uniform()).powf(-1.0 / (n - 1.0))
    }

    /// A centred normal of width sigma truncated to |x| < max, by rejection.
    pub fn truncated_normal(&mut self, sigma: f64, max: f64) -> f64 {
        loop {
            let x = sigma * self.normal();
            if x.abs() < max {
                return x;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mean(n: usize, mut f: impl FnMut() -> f64) -> f64 {
        (0..n).map(|_| f()).sum::<f64>() / n as f64
    }

    #[test]
    fn uniform_integers_cover_their_range_evenly() {
        let mut r = EventRng::new(3, 0, 0);
        let mut counts = [0u32; 4];
        for _ in 0..40000 {
            counts[r.integer_to(3) as usize] += 1;
        }
        assert!(
            counts.iter().all(|c| (*c as f64 - 10000.0).abs() < 400.0),
            "{counts:?}"
        );
        assert!((0..1000).all(|_| (0.0..1.0).contains(&r.uniform())));
    }

    #[test]
    fn streams_depend_on_every_key() {
        let draw = |s, p, e| EventRng::new(s, p, e).uniform();
        let base = draw(1, 2, 3);
        assert_eq!(base, draw(1, 2, 3));
        assert_ne!(base, draw(2, 2, 3));
        assert_ne!(base, draw(1, 3, 3));
        assert_ne!(base, draw(1, 2, 4));
    }

    #[test]
    fn distributions_have_their_means() {
        let mut r = EventRng::new(7, 0, 0);
        assert!((mean(20000, || r.poisson(4.0) as f64) - 4.0).abs() < 0.08);
        assert!((mean(20000, || r.poisson(50.0) as f64) - 50.0).abs() < 0.3);
        assert!((mean(20000, || r.gamma_int(2, 3.0)) - 6.0).abs() < 0.15);
        assert!((mean(20000, || r.beta_int(8, 3)) - 8.0 / 11.0).abs() < 0.01);
        // Power law with n = 5 above 75 has mean 75 * 4 / 3.
        assert!((mean(50000, || r.power_law(75.0, 5.0)) - 100.0).abs() < 1.5);
        assert_eq!(r.poisson(f64::NAN), 0);
    }

    #[test]
    fn breit_wigner_is_centred_and_truncated() {
        let mut r = EventRng::new(1, 1, 1);
        let xs: Vec<f64> = (0..20000)
            .map(|_| r.breit_wigner(91.19, 2.5, 10.0))
            .collect();
        assert!(xs.iter().all(|x| (x - 91.19).abs() < 25.0));
        let inside = xs.iter().filter(|x| (**x - 91.19).abs() < 1.25).count() as f64;
        // Within one half-width: atan(1) / atan(20) of the truncated Cauchy.
        assert!((inside / 20000.0 - 0.516).abs() < 0.015);
    }
}
