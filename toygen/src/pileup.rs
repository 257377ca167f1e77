//! The soft remnant: what the underlying event and 50 pileup interactions leave after PUPPI
//! (tens of low-pT particles spread over |eta| < 4.5). Charged pileup is removed by CHS, so
//! the charged part is the underlying event from the primary vertex.

use crate::constants::*;
use crate::event::Particle;
use crate::fragmentation::species;
use crate::kinematics::FourVec;
use crate::sampling::EventRng;

/// Appends the soft remnant (parton index -1): a Poisson number of particles, pT a minimum
/// plus an exponential, uniform in eta and phi, species as in fragmentation.
pub fn add_soft_remnant(rng: &mut EventRng, particles: &mut Vec<Particle>) {
    for _ in 0..rng.poisson(SOFT_MEAN) {
        let (pid, charge, m) = species(rng);
        let pt = SOFT_PT_MIN + SOFT_PT_MEAN * rng.exp1();
        let eta = rng.uniform_in(-SOFT_ETA_MAX, SOFT_ETA_MAX);
        let phi = rng.phi();
        let (s, c) = phi.sin_cos();
        let p = FourVec::from_p_m([pt * c, pt * s, pt * eta.sinh()], m);
        particles.push(Particle::prompt(p, pid, charge, -1));
    }
}
