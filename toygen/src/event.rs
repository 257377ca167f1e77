//! The in-memory event: partons, resonances, heavy hadrons and final particles.

use crate::kinematics::{FourVec, Momentum};

/// A parton of the hard process or of extra radiation, before fragmentation.
#[derive(Debug, Clone, Copy)]
pub struct Parton {
    /// Four-momentum.
    pub p: FourVec,
    /// PDG id (1..5 quarks, negative antiquarks, 21 gluon).
    pub pdg: i32,
    /// Index into `Event::resonances` of the resonance it comes from, -1 for none. The partons
    /// of one resonance are contiguous, and their particles keep its four-momentum.
    pub mother: i32,
}

/// A heavy-flavour hadron (B or D) as generated, before its decay.
#[derive(Debug, Clone, Copy)]
pub struct HeavyHadron {
    /// Four-momentum.
    pub p: FourVec,
    /// Index of the parton it came from.
    pub parton: i32,
    /// Decay length in the lab (mm).
    pub flight: f64,
}

/// A particle: first a hadron of the fragmentation, then a reconstructed PUPPI candidate.
#[derive(Debug, Clone, Copy)]
pub struct Particle {
    /// Four-momentum (smeared once the detector has seen it).
    pub p: FourVec,
    /// PDG id (B and D hadrons awaiting their decay carry their flavour's placeholder id).
    pub pid: i32,
    /// Electric charge in units of e.
    pub charge: i32,
    /// Production vertex (mm), relative to the primary vertex.
    pub vertex: [f64; 3],
    /// Index of the parton it came from, -1 for the soft remnant.
    pub parton: i32,
    /// PDG id of the hadron whose decay made it (B, D or K_S placeholder ids), 0 for none.
    pub origin: i32,
    /// Measured transverse impact parameter (mm); 0 for neutrals.
    pub d0: f64,
    /// Its resolution (mm).
    pub d0err: f64,
    /// Measured longitudinal impact parameter (mm).
    pub dz: f64,
    /// Its resolution (mm).
    pub dzerr: f64,
}

impl Particle {
    /// A prompt particle from the primary vertex, not yet measured.
    pub fn prompt(p: FourVec, pid: i32, charge: i32, parton: i32) -> Self {
        Particle {
            p,
            pid,
            charge,
            vertex: [0.0; 3],
            parton,
            origin: 0,
            d0: 0.0,
            d0err: 0.0,
            dz: 0.0,
            dzerr: 0.0,
        }
    }

    /// A decay product of `parent` made at `vertex`; it inherits the parent's parton.
    pub fn daughter(
        p: FourVec,
        pid: i32,
        charge: i32,
        parent: &Particle,
        vertex: [f64; 3],
    ) -> Self {
        Particle {
            vertex,
            origin: parent.pid,
            ..Particle::prompt(p, pid, charge, parent.parton)
        }
    }

    /// Distance of the production vertex from the primary vertex (mm).
    pub fn displacement(&self) -> f64 {
        self.vertex.iter().map(|x| x * x).sum::<f64>().sqrt()
    }
}

impl Momentum for Particle {
    fn p4(&self) -> FourVec {
        self.p
    }
    fn set_p4(&mut self, p: FourVec) {
        self.p = p;
    }
}

/// A whole event; buffers are reused from one event to the next.
#[derive(Debug, Default)]
pub struct Event {
    /// Decaying parents whose daughters conserve their four-momentum: the two bosons of the
    /// signal processes, the two top quarks of ttbar.
    pub resonances: Vec<FourVec>,
    /// Partons to fragment.
    pub partons: Vec<Parton>,
    /// B hadrons, in order of creation.
    pub b_hadrons: Vec<HeavyHadron>,
    /// D hadrons from c quarks (not from B decays).
    pub c_hadrons: Vec<HeavyHadron>,
    /// Final particles, in generation order (as Delphes, not sorted in pT).
    pub particles: Vec<Particle>,
}

impl Event {
    /// Empties the event, keeping the allocations.
    pub fn clear(&mut self) {
        self.resonances.clear();
        self.partons.clear();
        self.b_hadrons.clear();
        self.c_hadrons.clear();
        self.particles.clear();
    }

    /// Appends a parton.
    pub fn add_parton(&mut self, p: FourVec, pdg: i32, mother: i32) {
        self.partons.push(Parton { p, pdg, mother });
    }
}
