//! The clustering: FastJet's tiled N² strategy for the generalised-kt family.
//!
//! Each pseudojet keeps its geometric nearest neighbour within R (searched only in the
//! neighbouring tiles) and d_i = ΔR²_{i,NN} · min(pT^2p_i, pT^2p_NN), or R² · pT^2p_i without
//! a neighbour (the beam distance). The smallest d_i is the next step (a pair if it has a
//! neighbour, else a beam merge); only pseudojets near the two old and the new one are updated.
//!
//! Conventions that decide ties, as in FastJet: a pair counts only when ΔR² < R² (at ΔR = R the
//! beam wins); a nearest neighbour is replaced only by a strictly closer one; the step is the
//! first smallest d_i in slot order, where a removed slot is refilled by the last one.

use crate::definition::JetDefinition;
use crate::error::JetError;
use crate::pseudojet::{PseudoJet, rap_phi_distance2};
use crate::tiling::Tiling;

/// "No pseudojet" in the index fields.
const NONE: u32 = u32::MAX;

/// The most input particles one clustering takes (jet ids go up to twice that).
const MAX_PARTICLES: usize = 1 << 30;

/// What the search needs of a live pseudojet, kept compact for the neighbour loops.
#[derive(Debug, Clone, Copy)]
struct Brief {
    rap: f64,
    phi: f64,
    /// pT^2p of the algorithm.
    scale: f64,
    /// ΔR² to the nearest neighbour (R² without one).
    nn_dist: f64,
    /// The neighbour's scale (its own without one, so d_i is the beam distance).
    nn_scale: f64,
    /// Jet id (index into the sequence's jets).
    id: u32,
    /// Jet id of the nearest neighbour, or NONE.
    nn: u32,
    tile: u32,
    /// Doubly linked list of the slots in the same tile.
    prev: u32,
    next: u32,
}

impl Brief {
    #[inline]
    fn d(&self) -> f64 {
        self.nn_dist * self.scale.min(self.nn_scale)
    }
}

/// The result of clustering one set of particles: every pseudojet made, and its history.
#[derive(Debug, Clone)]
pub struct ClusterSequence {
    definition: JetDefinition,
    n_inputs: usize,
    /// Inputs first (same order), then each merged pseudojet in the order it was made.
    jets: Vec<PseudoJet>,
    /// For each merged jet (id − n_inputs), its two parents (lower id first).
    parents: Vec<(u32, u32)>,
    /// Jets that merged with the beam, in the order they did.
    beam: Vec<u32>,
}

impl ClusterSequence {
    /// Clusters `particles` (E-scheme); a non-finite component is an error naming the particle.
    pub fn new(particles: &[PseudoJet], definition: &JetDefinition) -> Result<Self, JetError> {
        if particles.len() > MAX_PARTICLES {
            return Err(JetError::TooManyParticles(particles.len()));
        }
        if let Some((index, p)) = particles.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(JetError::NonFinite {
                index,
                px: p.px,
                py: p.py,
                pz: p.pz,
                e: p.e,
            });
        }
        let n = particles.len();
        let mut seq = ClusterSequence {
            definition: *definition,
            n_inputs: n,
            jets: Vec::with_capacity(2 * n),
            parents: Vec::with_capacity(n),
            beam: Vec::new(),
        };
        seq.jets.extend_from_slice(particles);
        if n > 0 {
            TiledRun::new(&mut seq).run(&mut seq);
        }
        Ok(seq)
    }

    /// The jet definition used.
    pub fn definition(&self) -> &JetDefinition {
        &self.definition
    }

    /// The number of input particles.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// The pseudojet with this id (inputs are ids 0..n_inputs).
    pub fn jet(&self, id: usize) -> &PseudoJet {
        &self.jets[id]
    }

    /// The ids of the jets with pT ≥ pt_min that merged with the beam, by decreasing pT
    /// (FastJet's `sorted_by_pt(inclusive_jets(pt_min))`; equal pT keep their merging order).
    pub fn inclusive_jets(&self, pt_min: f64) -> Vec<usize> {
        let cut2 = pt_min * pt_min;
        let mut ids: Vec<usize> = self
            .beam
            .iter()
            .map(|&id| id as usize)
            .filter(|&id| self.jets[id].pt2() >= cut2)
            .collect();
        ids.sort_by(|&a, &b| self.jets[b].pt2().total_cmp(&self.jets[a].pt2()));
        ids
    }

    /// The two parents of a merged jet, the one with the larger pT² first (FastJet's
    /// `has_parents`); `None` for an input particle.
    pub fn parents(&self, id: usize) -> Option<(usize, usize)> {
        let k = id.checked_sub(self.n_inputs)?;
        let (a, b) = self.parents[k];
        let (a, b) = (a as usize, b as usize);
        if self.jets[a].pt2() < self.jets[b].pt2() {
            Some((b, a))
        } else {
            Some((a, b))
        }
    }

    /// The input indices of the particles in a jet, in increasing order.
    pub fn constituents(&self, id: usize) -> Vec<usize> {
        let mut out = Vec::new();
        self.constituents_into(id, &mut out);
        out.sort_unstable();
        out
    }

    /// Appends the input indices of a jet's particles to `out`, in tree order.
    pub fn constituents_into(&self, id: usize, out: &mut Vec<usize>) {
        let mut stack = vec![id];
        while let Some(j) = stack.pop() {
            match j.checked_sub(self.n_inputs) {
                None => out.push(j),
                Some(k) => {
                    let (a, b) = self.parents[k];
                    stack.push(b as usize);
                    stack.push(a as usize);
                }
            }
        }
    }

    /// Records the merge of jets `a` and `b`; returns the new jet's id.
    fn merge(&mut self, a: u32, b: u32) -> u32 {
        let p = self.jets[a as usize].add(&self.jets[b as usize]);
        self.jets.push(p);
        self.parents.push((a.min(b), a.max(b)));
        (self.jets.len() - 1) as u32
    }
}

/// The working state of one tiled clustering.
struct TiledRun {
    tiling: Tiling,
    r2: f64,
    /// Live pseudojets in slots 0..n.
    briefs: Vec<Brief>,
    /// d_i of each slot, contiguous for the minimum search.
    d: Vec<f64>,
    /// Slot of each jet id.
    slot_of: Vec<u32>,
    /// First slot of each tile's list.
    head: Vec<u32>,
    /// Tiles already in the current step's union.
    tagged: Vec<bool>,
}

impl TiledRun {
    fn new(seq: &mut ClusterSequence) -> Self {
        let def = seq.definition;
        let n = seq.n_inputs;
        let r = def.radius();
        let mut briefs: Vec<Brief> = seq
            .jets
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let scale = def.scale(p);
                Brief {
                    rap: p.rap(),
                    phi: p.phi(),
                    scale,
                    nn_dist: r * r,
                    nn_scale: scale,
                    id: i as u32,
                    nn: NONE,
                    tile: 0,
                    prev: NONE,
                    next: NONE,
                }
            })
            .collect();
        let (lo, hi) = briefs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), b| {
                (lo.min(b.rap), hi.max(b.rap))
            });
        let tiling = Tiling::new(r, lo, hi);
        let n_tiles = tiling.len();
        let mut run = TiledRun {
            tiling,
            r2: r * r,
            briefs: Vec::new(),
            d: Vec::with_capacity(n),
            slot_of: vec![NONE; 2 * n],
            head: vec![NONE; n_tiles],
            tagged: vec![false; n_tiles],
        };
        for (slot, b) in briefs.iter_mut().enumerate() {
            b.tile = run.tiling.tile(b.rap, b.phi) as u32;
            run.slot_of[slot] = slot as u32;
        }
        run.briefs = briefs;
        for slot in 0..n {
            run.link(slot);
        }
        run.initial_neighbours();
        run.d = run.briefs.iter().map(Brief::d).collect();
        run
    }

    /// Puts a slot at the head of its tile's list.
    #[inline]
    fn link(&mut self, slot: usize) {
        let tile = self.briefs[slot].tile as usize;
        let old = self.head[tile];
        self.briefs[slot].prev = NONE;
        self.briefs[slot].next = old;
        if old != NONE {
            self.briefs[old as usize].prev = slot as u32;
        }
        self.head[tile] = slot as u32;
    }

    /// Takes a slot out of its tile's list.
    #[inline]
    fn unlink(&mut self, slot: usize) {
        let Brief {
            prev, next, tile, ..
        } = self.briefs[slot];
        if prev == NONE {
            self.head[tile as usize] = next;
        } else {
            self.briefs[prev as usize].next = next;
        }
        if next != NONE {
            self.briefs[next as usize].prev = prev;
        }
    }

    /// Frees an unlinked slot by moving the last live slot into it.
    #[inline]
    fn remove_slot(&mut self, slot: usize) {
        let last = self.briefs.len() - 1;
        if slot != last {
            let moved = self.briefs[last];
            self.briefs[slot] = moved;
            self.d[slot] = self.d[last];
            self.slot_of[moved.id as usize] = slot as u32;
            if moved.prev == NONE {
                self.head[moved.tile as usize] = slot as u32;
            } else {
                self.briefs[moved.prev as usize].next = slot as u32;
            }
            if moved.next != NONE {
                self.briefs[moved.next as usize].prev = slot as u32;
            }
        }
        self.briefs.pop();
        self.d.pop();
    }

    #[inline]
    fn dist(&self, a: usize, b: usize) -> f64 {
        let (a, b) = (&self.briefs[a], &self.briefs[b]);
        rap_phi_distance2(a.rap, a.phi, b.rap, b.phi)
    }

    /// Offers `b` as nearest neighbour of `a` at squared distance `dist`.
    #[inline]
    fn offer(&mut self, a: usize, b: usize, dist: f64) {
        if dist < self.briefs[a].nn_dist {
            let (id, scale) = (self.briefs[b].id, self.briefs[b].scale);
            let ba = &mut self.briefs[a];
            ba.nn_dist = dist;
            ba.nn = id;
            ba.nn_scale = scale;
        }
    }

    /// Every pair in the same or adjacent tiles once: tile pairs (t, u ≥ t).
    fn initial_neighbours(&mut self) {
        let mut nb = [0usize; 9];
        for t in 0..self.tiling.len() {
            let mut i = self.head[t];
            if i == NONE {
                continue;
            }
            let count = self.tiling.neighbourhood(t, &mut nb);
            while i != NONE {
                let a = i as usize;
                let mut j = self.briefs[a].next;
                while j != NONE {
                    let b = j as usize;
                    let dist = self.dist(a, b);
                    self.offer(a, b, dist);
                    self.offer(b, a, dist);
                    j = self.briefs[b].next;
                }
                for &u in &nb[..count] {
                    if u <= t {
                        continue;
                    }
                    let mut j = self.head[u];
                    while j != NONE {
                        let b = j as usize;
                        let dist = self.dist(a, b);
                        self.offer(a, b, dist);
                        self.offer(b, a, dist);
                        j = self.briefs[b].next;
                    }
                }
                i = self.briefs[a].next;
            }
        }
    }

    /// Forgets slot `a`'s neighbour and searches its neighbourhood again: its own tile first,
    /// then only the neighbouring tiles that could hold a strictly closer pseudojet.
    fn find_neighbour(&mut self, a: usize) {
        let r2 = self.r2;
        let b = &mut self.briefs[a];
        b.nn_dist = r2;
        b.nn = NONE;
        b.nn_scale = b.scale;
        let (own, rap, phi) = (b.tile as usize, b.rap, b.phi);
        self.scan_tile(a, own);
        let mut nb = [0usize; 9];
        let count = self.tiling.neighbourhood(own, &mut nb);
        for &u in &nb[..count] {
            if u != own && self.tiling.min_distance2(u, rap, phi) < self.briefs[a].nn_dist {
                self.scan_tile(a, u);
            }
        }
    }

    /// Offers every pseudojet of tile `u` (but `a` itself) as neighbour of `a`.
    #[inline]
    fn scan_tile(&mut self, a: usize, u: usize) {
        let mut j = self.head[u];
        while j != NONE {
            let c = j as usize;
            if c != a {
                let dist = self.dist(a, c);
                self.offer(a, c, dist);
            }
            j = self.briefs[c].next;
        }
    }

    /// Adds a tile's neighbourhood to the step's union.
    fn add_to_union(&mut self, tile: usize, union: &mut Vec<usize>) {
        let mut nb = [0usize; 9];
        let count = self.tiling.neighbourhood(tile, &mut nb);
        for &u in &nb[..count] {
            if !self.tagged[u] {
                self.tagged[u] = true;
                union.push(u);
            }
        }
    }

    /// The slot with the smallest d_i (the first of equal ones).
    ///
    /// Four running minima, then a search for the first slot holding the minimum: the same
    /// answer as one strict-less-than pass, without every comparison waiting on the last.
    #[inline]
    fn smallest(&self) -> usize {
        let chunks = self.d.chunks_exact(4);
        let rest = chunks.remainder();
        let mut m = [f64::INFINITY; 4];
        for c in chunks {
            for k in 0..4 {
                if c[k] < m[k] {
                    m[k] = c[k];
                }
            }
        }
        let mut best = m[0].min(m[1]).min(m[2].min(m[3]));
        for &x in rest {
            if x < best {
                best = x;
            }
        }
        // Only an all-NaN or all-infinite table finds nothing; then the first slot goes, as in
        // a single strict pass.
        self.d.iter().position(|&x| x == best).unwrap_or(0)
    }

    fn run(mut self, seq: &mut ClusterSequence) {
        let def = seq.definition;
        let mut union = Vec::with_capacity(27);
        while !self.briefs.is_empty() {
            let a = self.smallest();
            let a_id = self.briefs[a].id;
            let b_id = self.briefs[a].nn;
            union.clear();
            let new_slot = if b_id == NONE {
                seq.beam.push(a_id);
                self.add_to_union(self.briefs[a].tile as usize, &mut union);
                self.unlink(a);
                self.remove_slot(a);
                None
            } else {
                let b = self.slot_of[b_id as usize] as usize;
                let new_id = seq.merge(a_id, b_id);
                // The lower slot takes the new jet, so the refill from the end cannot move it.
                let (keep, drop) = if a < b { (a, b) } else { (b, a) };
                self.add_to_union(self.briefs[keep].tile as usize, &mut union);
                self.add_to_union(self.briefs[drop].tile as usize, &mut union);
                self.unlink(keep);
                self.unlink(drop);
                let p = seq.jets[new_id as usize];
                let scale = def.scale(&p);
                let (rap, phi) = (p.rap(), p.phi());
                let tile = self.tiling.tile(rap, phi);
                self.briefs[keep] = Brief {
                    rap,
                    phi,
                    scale,
                    nn_dist: self.r2,
                    nn_scale: scale,
                    id: new_id,
                    nn: NONE,
                    tile: tile as u32,
                    prev: NONE,
                    next: NONE,
                };
                self.slot_of[new_id as usize] = keep as u32;
                self.link(keep);
                self.add_to_union(tile, &mut union);
                self.remove_slot(drop);
                Some(self.slot_of[new_id as usize] as usize)
            };
            for &t in &union {
                self.tagged[t] = false;
                let mut i = self.head[t];
                while i != NONE {
                    let s = i as usize;
                    let nn = self.briefs[s].nn;
                    if nn != NONE && (nn == a_id || nn == b_id) {
                        self.find_neighbour(s);
                    }
                    if let Some(k) = new_slot
                        && s != k
                    {
                        let dist = self.dist(s, k);
                        self.offer(s, k, dist);
                        self.offer(k, s, dist);
                    }
                    self.d[s] = self.briefs[s].d();
                    i = self.briefs[s].next;
                }
            }
            if let Some(k) = new_slot {
                self.d[k] = self.briefs[k].d();
            }
        }
    }
}

#[cfg(test)]
#[path = "cluster_tests.rs"]
mod tests;
