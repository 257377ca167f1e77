//! One event's jets: clustering, selection, substructure and ghost-matched flavour.

use hh4b_jets::{ClusterSequence, JetDefinition, JetError, PseudoJet, SoftDrop, Trimming};

/// Ghosts carry the B hadron's direction with a momentum this many times smaller: far below
/// the last bit of any real particle's momentum, so they do not change the jets.
const GHOST_SCALE: f64 = 1e-18;

/// The hadron flavour of a jet with a B-hadron ghost (PDG's b).
const B_FLAVOUR: i32 = 5;

/// The per-jet products of one event, jets by decreasing pT.
#[derive(Debug, Default)]
pub(crate) struct EventJets {
    /// (px, py, pz, E) of each jet.
    pub p4: Vec<PseudoJet>,
    /// Number of (real) particles of each jet.
    pub n_constituents: Vec<i32>,
    /// Particle indices of all jets, concatenated in jet order, increasing within a jet.
    pub constituents: Vec<i32>,
    /// Soft-drop mass of each jet (if asked for).
    pub sd_mass: Vec<f64>,
    /// Trimmed mass of each jet (if asked for).
    pub trimmed_mass: Vec<f64>,
    /// Hadron flavour of each jet (if asked for).
    pub hadron_flavour: Vec<i32>,
}

/// What to compute per event.
#[derive(Debug, Clone)]
pub(crate) struct EventSpec {
    pub definition: JetDefinition,
    pub pt_min: f64,
    pub eta_max: Option<f64>,
    pub soft_drop: Option<SoftDrop>,
    pub trimming: Option<Trimming>,
    pub hadron_flavour: bool,
}

/// Where a non-finite input sits, so the error can name its column.
#[derive(Debug)]
pub(crate) enum BadInput {
    /// A particle (index in the event) or B hadron (index among them) is NaN or infinite.
    NonFinite {
        /// Whether it is a B-hadron ghost rather than a particle.
        ghost: bool,
        /// Its index in its list.
        index: usize,
    },
    /// Any other clustering failure.
    Jets(JetError),
}

impl EventSpec {
    /// Clusters `particles` (plus B-hadron `ghosts`, if flavour is asked for) into jets.
    pub(crate) fn jets(
        &self,
        particles: &[PseudoJet],
        ghosts: &[PseudoJet],
    ) -> Result<EventJets, BadInput> {
        let n = particles.len();
        let mut input = Vec::with_capacity(n + ghosts.len());
        input.extend_from_slice(particles);
        if self.hadron_flavour {
            input.extend(ghosts.iter().map(|g| {
                PseudoJet::new(
                    g.px * GHOST_SCALE,
                    g.py * GHOST_SCALE,
                    g.pz * GHOST_SCALE,
                    g.e * GHOST_SCALE,
                )
            }));
        }
        let seq = ClusterSequence::new(&input, &self.definition).map_err(|e| match e {
            JetError::NonFinite { index, .. } => BadInput::NonFinite {
                ghost: index >= n,
                index: if index >= n { index - n } else { index },
            },
            other => BadInput::Jets(other),
        })?;
        let mut out = EventJets::default();
        let mut members = Vec::new();
        let mut parts = Vec::new();
        for id in seq.inclusive_jets(self.pt_min) {
            let jet = seq.jet(id);
            if self.eta_max.is_some_and(|m| jet.eta().abs() >= m) {
                continue;
            }
            members.clear();
            seq.constituents_into(id, &mut members);
            members.sort_unstable();
            // Ghosts have the highest indices, so the real particles come first.
            let real = members.partition_point(|&i| i < n);
            if real == 0 {
                // A jet of ghosts only (possible with pt_min = 0) is not a jet.
                continue;
            }
            out.p4.push(*jet);
            out.n_constituents.push(real as i32);
            out.constituents
                .extend(members[..real].iter().map(|&i| i as i32));
            if self.hadron_flavour {
                out.hadron_flavour
                    .push(if real < members.len() { B_FLAVOUR } else { 0 });
            }
            if self.soft_drop.is_some() || self.trimming.is_some() {
                parts.clear();
                parts.extend(members[..real].iter().map(|&i| particles[i]));
            }
            if let Some(sd) = &self.soft_drop {
                out.sd_mass
                    .push(sd.groom(&parts).map_err(BadInput::Jets)?.m());
            }
            if let Some(t) = &self.trimming {
                out.trimmed_mass
                    .push(t.trim(jet, &parts).map_err(BadInput::Jets)?.m());
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_jets::Algorithm;

    fn spec(flavour: bool) -> EventSpec {
        EventSpec {
            definition: JetDefinition::new(Algorithm::AntiKt, 0.4).unwrap(),
            pt_min: 0.0,
            eta_max: None,
            soft_drop: None,
            trimming: None,
            hadron_flavour: flavour,
        }
    }

    #[test]
    fn ghosts_tag_jets_without_changing_them() {
        let p = [
            PseudoJet::massless(80.0, 0.0, 1.0),
            PseudoJet::massless(20.0, 0.1, 1.1),
            PseudoJet::massless(40.0, 1.5, 4.0),
        ];
        let b = [
            PseudoJet::massless(50.0, 0.05, 1.05),
            PseudoJet::massless(30.0, -3.0, 2.0),
        ];
        let plain = spec(false).jets(&p, &b).unwrap();
        let tagged = spec(true).jets(&p, &b).unwrap();
        assert_eq!(plain.p4, tagged.p4);
        assert_eq!(tagged.constituents, vec![0, 1, 2]);
        assert_eq!(tagged.hadron_flavour, vec![5, 0]);
        assert!(plain.hadron_flavour.is_empty());
    }

    #[test]
    fn a_nan_ghost_is_told_apart_from_a_nan_particle() {
        let p = [PseudoJet::massless(80.0, 0.0, 1.0)];
        let b = [PseudoJet::new(f64::NAN, 0.0, 0.0, 1.0)];
        match spec(true).jets(&p, &b) {
            Err(BadInput::NonFinite { ghost, index }) => assert!(ghost && index == 0),
            other => panic!("{other:?}"),
        }
    }
}
