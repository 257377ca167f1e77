//! Four-vectors, boosts and the two momentum-conserving operations the toy is built on:
//! isotropic two-body decays and the rescaling of a particle set into a target four-momentum.

use std::ops::{Add, AddAssign, Sub};

/// A four-momentum (px, py, pz, E) in GeV.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FourVec {
    /// x component of the momentum.
    pub px: f64,
    /// y component of the momentum.
    pub py: f64,
    /// z (beam) component of the momentum.
    pub pz: f64,
    /// Energy.
    pub e: f64,
}

impl FourVec {
    /// A four-vector from its components.
    pub fn new(px: f64, py: f64, pz: f64, e: f64) -> Self {
        Self { px, py, pz, e }
    }

    /// An on-shell four-vector from a three-momentum and a mass.
    pub fn from_p_m(p: [f64; 3], m: f64) -> Self {
        let e = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + m * m).sqrt();
        Self::new(p[0], p[1], p[2], e)
    }

    /// An on-shell four-vector from transverse momentum, rapidity, azimuth and mass.
    pub fn from_pt_y_phi_m(pt: f64, y: f64, phi: f64, m: f64) -> Self {
        let mt = (pt * pt + m * m).sqrt();
        let (s, c) = phi.sin_cos();
        Self::new(pt * c, pt * s, mt * y.sinh(), mt * y.cosh())
    }

    /// The three-momentum.
    pub fn p3(&self) -> [f64; 3] {
        [self.px, self.py, self.pz]
    }

    /// |p|.
    pub fn p(&self) -> f64 {
        (self.px * self.px + self.py * self.py + self.pz * self.pz).sqrt()
    }

    /// Transverse momentum (a plain square root: `hypot`'s overflow care is slow and not
    /// needed at collider momenta).
    pub fn pt(&self) -> f64 {
        (self.px * self.px + self.py * self.py).sqrt()
    }

    /// Invariant mass; negative m^2 from rounding is returned as 0.
    pub fn m(&self) -> f64 {
        let m2 = self.e * self.e - self.px * self.px - self.py * self.py - self.pz * self.pz;
        m2.max(0.0).sqrt()
    }

    /// Pseudorapidity (0 for a particle along the beam, which the detector drops anyway).
    /// Computed as sign(pz) ln((|p| + |pz|) / pT): exact, stable, and cheaper than `asinh`.
    pub fn eta(&self) -> f64 {
        let pt = self.pt();
        if pt > 0.0 {
            ((self.p() + self.pz.abs()) / pt).ln().copysign(self.pz)
        } else {
            0.0
        }
    }

    /// Azimuth in (-pi, pi].
    pub fn phi(&self) -> f64 {
        self.py.atan2(self.px)
    }

    /// The velocity vector beta = p / E of the frame in which this four-vector is at rest.
    pub fn beta(&self) -> [f64; 3] {
        [self.px / self.e, self.py / self.e, self.pz / self.e]
    }

    /// This four-vector seen from a frame moving with velocity -beta (i.e. boosted by beta).
    pub fn boost(&self, b: [f64; 3]) -> Self {
        let b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        if b2 <= 0.0 {
            return *self;
        }
        let gamma = 1.0 / (1.0 - b2).max(1e-300).sqrt();
        let bp = b[0] * self.px + b[1] * self.py + b[2] * self.pz;
        let k = (gamma - 1.0) * bp / b2 + gamma * self.e;
        Self::new(
            self.px + k * b[0],
            self.py + k * b[1],
            self.pz + k * b[2],
            gamma * (self.e + bp),
        )
    }
}

impl Add for FourVec {
    type Output = FourVec;
    fn add(self, o: FourVec) -> FourVec {
        FourVec::new(self.px + o.px, self.py + o.py, self.pz + o.pz, self.e + o.e)
    }
}

impl Sub for FourVec {
    type Output = FourVec;
    fn sub(self, o: FourVec) -> FourVec {
        FourVec::new(self.px - o.px, self.py - o.py, self.pz - o.pz, self.e - o.e)
    }
}

impl AddAssign for FourVec {
    fn add_assign(&mut self, o: FourVec) {
        *self = *self + o;
    }
}

/// Magnitude of the daughters' momentum in a two-body decay M -> m1 m2 (0 at threshold).
pub fn two_body_momentum(big_m: f64, m1: f64, m2: f64) -> f64 {
    let a = (big_m * big_m - (m1 + m2) * (m1 + m2)) * (big_m * big_m - (m1 - m2) * (m1 - m2));
    a.max(0.0).sqrt() / (2.0 * big_m)
}

/// A unit vector from cos(theta) and phi.
pub fn unit_vector(cos_theta: f64, phi: f64) -> [f64; 3] {
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (s, c) = phi.sin_cos();
    [sin_theta * c, sin_theta * s, cos_theta]
}

/// Decays `parent` into daughters of masses m1, m2 emitted back to back along `direction`
/// (a unit vector in the parent rest frame; isotropic when drawn uniformly on the sphere).
pub fn two_body_decay(parent: FourVec, m1: f64, m2: f64, direction: [f64; 3]) -> [FourVec; 2] {
    let q = two_body_momentum(parent.m(), m1, m2);
    let p = direction.map(|d| d * q);
    let b = parent.beta();
    [
        FourVec::from_p_m(p, m1).boost(b),
        FourVec::from_p_m(p.map(|x| -x), m2).boost(b),
    ]
}

/// Anything that carries a four-momentum (a bare four-vector, a particle).
pub trait Momentum {
    /// The four-momentum.
    fn p4(&self) -> FourVec;
    /// Replaces the four-momentum.
    fn set_p4(&mut self, p: FourVec);
}

impl Momentum for FourVec {
    fn p4(&self) -> FourVec {
        *self
    }
    fn set_p4(&mut self, p: FourVec) {
        *self = p;
    }
}

/// Rescales a set of four-momenta so that they sum exactly to `target`.
///
/// The set is boosted to its own rest frame, its three-momenta are scaled by the one factor
/// that gives the target mass (masses kept), and it is boosted to the target's frame: the
/// way a hadronising colour singlet keeps its parent's four-momentum. Returns false, leaving
/// the set untouched, when the target mass does not exceed the sum of the masses.
pub fn rescale_into<T: Momentum>(items: &mut [T], target: FourVec) -> bool {
    let masses_sum: f64 = items.iter().map(|p| p.p4().m()).sum();
    let target_m = target.m();
    if items.is_empty() || target_m <= masses_sum {
        return false;
    }
    let total = items.iter().fold(FourVec::default(), |s, p| s + p.p4());
    let to_rest = total.beta().map(|x| -x);
    for it in items.iter_mut() {
        it.set_p4(it.p4().boost(to_rest));
    }
    let scale = mass_scale(items, target_m);
    let to_target = target.beta();
    for it in items.iter_mut() {
        let p = it.p4();
        let scaled = FourVec::from_p_m(p.p3().map(|x| x * scale), p.m());
        it.set_p4(scaled.boost(to_target));
    }
    true
}

/// Solves sum_i sqrt(s^2 |p_i|^2 + m_i^2) = target for s >= 0 by Newton's method.
///
/// The sum is convex and increasing in s >= 0: from any start Newton lands at or above the
/// root and then descends monotonically. The root is near 1 here (the set already has about
/// the right mass), so that is where it starts.
fn mass_scale<T: Momentum>(items: &[T], target: f64) -> f64 {
    let mut s: f64 = 1.0;
    for _ in 0..60 {
        let (mut f, mut df) = (-target, 0.0);
        for it in items {
            let p = it.p4();
            let pp = p.px * p.px + p.py * p.py + p.pz * p.pz;
            let m2 = (p.e * p.e - pp).max(0.0);
            let e = (s * s * pp + m2).sqrt();
            f += e;
            if e > 0.0 {
                df += s * pp / e;
            }
        }
        if df <= 0.0 {
            break;
        }
        let step = f / df;
        s = (s - step).abs();
        if step.abs() < 1e-10 * s.max(1.0) {
            break;
        }
    }
    s.max(0.0)
}

/// Wraps an azimuth difference into (-pi, pi] (by rounding, cheaper than a float modulo).
pub fn wrap_phi(dphi: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let d = dphi - TAU * (dphi / TAU).round();
    if d <= -PI { d + TAU } else { d }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn boost_preserves_mass_and_round_trips() {
        let p = FourVec::from_pt_y_phi_m(40.0, 1.3, 0.7, 125.0);
        let b = [0.3, -0.2, 0.5];
        let q = p.boost(b);
        assert!(close(q.m(), 125.0, 1e-10));
        let back = q.boost(b.map(|x| -x));
        assert!(close(back.px, p.px, 1e-10) && close(back.e, p.e, 1e-10));
        let rest = p.boost(p.beta().map(|x| -x));
        assert!(rest.p() < 1e-9 && close(rest.e, 125.0, 1e-10));
    }

    #[test]
    fn two_body_decay_conserves_four_momentum() {
        let parent = FourVec::from_pt_y_phi_m(80.0, -0.4, 2.0, 125.0);
        let [a, b] = two_body_decay(parent, 4.8, 4.8, unit_vector(0.3, 1.1));
        let s = a + b;
        assert!(close(s.px, parent.px, 1e-10) && close(s.pz, parent.pz, 1e-10));
        assert!(close(s.m(), 125.0, 1e-10));
        assert!(close(a.m(), 4.8, 1e-8));
    }

    #[test]
    fn rescale_hits_the_target_exactly() {
        let mut v = vec![
            FourVec::from_p_m([3.0, 0.1, 20.0], 0.14),
            FourVec::from_p_m([1.0, -0.3, 9.0], 0.0),
            FourVec::from_p_m([-0.2, 0.4, 4.0], 0.49),
        ];
        let target = FourVec::from_pt_y_phi_m(30.0, 1.0, 0.2, 20.0);
        assert!(rescale_into(&mut v, target));
        let s = v.iter().fold(FourVec::default(), |s, p| s + *p);
        assert!(close(s.px, target.px, 1e-9) && close(s.e, target.e, 1e-9));
        assert!(close(v[2].m(), 0.49, 1e-6));
        let mut too_light = [FourVec::from_p_m([0.0, 0.0, 1.0], 5.0)];
        assert!(!rescale_into(
            &mut too_light,
            FourVec::new(0.0, 0.0, 0.0, 1.0)
        ));
    }

    #[test]
    fn wrap_phi_stays_in_range() {
        for d in [-7.0, -3.2, 0.0, 3.2, 7.0, std::f64::consts::PI] {
            let w = wrap_phi(d);
            assert!(w > -std::f64::consts::PI - 1e-12 && w <= std::f64::consts::PI + 1e-12);
            assert!(close(w.sin(), d.sin(), 1e-12) && close(w.cos(), d.cos(), 1e-12));
        }
    }
}
